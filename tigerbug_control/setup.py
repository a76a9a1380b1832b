from glob import glob

from setuptools import find_packages, setup

package_name = 'tigerbug_control'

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
    description='TigerBug gait controller (fixed gaits and the restrictedness free gait) and posture controller nodes.',
    license='MIT',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'gait_controller = tigerbug_control.gait_controller:main',
            'posture_controller = tigerbug_control.posture_controller:main',
            'robot_side = tigerbug_control.robot_side:main',
        ],
    },
)
