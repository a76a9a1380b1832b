from glob import glob

from setuptools import find_packages, setup

package_name = 'tigerbug'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TigerBug developers',
    maintainer_email='tigerbug@example.com',
    description='ROS-free core library of the TigerBug hexapod: robot model, kinematics, gaits, SSC-32 protocol and emulator, simulation; and the `tigerbug` command.',
    license='MIT',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'tigerbug = tigerbug.cli:main',
        ],
    },
)
