from glob import glob

from setuptools import find_packages, setup

package_name = 'tigerbug_teleop'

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
    description='Keyboard teleoperation of TigerBug: cmd_vel, body_pose_cmd and gait services.',
    license='MIT',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'teleop_keyboard = tigerbug_teleop.teleop_keyboard:main',
            'teleop_joy = tigerbug_teleop.teleop_joy:main',
        ],
    },
)
