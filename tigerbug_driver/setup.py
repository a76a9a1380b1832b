from glob import glob

from setuptools import find_packages, setup

package_name = 'tigerbug_driver'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
        ('share/' + package_name + '/urdf', ['urdf/tigerbug.urdf']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TigerBug developers',
    maintainer_email='tigerbug@example.com',
    description='TigerBug SSC-32 driver node and the virtual TigerBug (SSC-32 emulator on a pseudo-terminal plus body motion).',
    license='MIT',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'ssc32_driver = tigerbug_driver.ssc32_driver:main',
            'virtual_tigerbug = tigerbug_driver.virtual_tigerbug:main',
            'state_publisher = tigerbug_driver.state_publisher:main',
        ],
    },
)
