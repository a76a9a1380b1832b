from glob import glob

from setuptools import find_packages, setup

package_name = 'tigerbug'

setup(
    name=package_name,
    version='0.1.0',
    # tigerbug (core), tigerbug.ros (ROS glue), tigerbug.cli (the command and its tools). The test
    # support (test_support/tigerbug_testing) is not installed.
    packages=find_packages(include=['tigerbug', 'tigerbug.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
    ],
    # The pure core needs numpy, pyserial and PyYAML (and MuJoCo for the physics body,
    # tigerbug.sim.mujoco_body, imported only when used); tigerbug.ros and tigerbug.cli need rclpy and the
    # message packages (from ROS, see package.xml), the tools rosbags and matplotlib.
    install_requires=['setuptools', 'numpy', 'pyserial', 'PyYAML', 'mujoco'],
    zip_safe=True,
    maintainer='TigerBug developers',
    maintainer_email='tigerbug@example.com',
    description='ROS-free core library of the TigerBug hexapod: robot model, kinematics, gaits, SSC-32 protocol and emulator, simulation; and the `tigerbug` command.',
    license='MIT',
    extras_require={
        'tools': ['rosbags', 'matplotlib', 'scipy'],
        'tune': ['nevergrad', 'dask', 'distributed', 'matplotlib'],     # tigerbug.tune (`tigerbug tune`)
        'test': ['pytest', 'pytest-timeout', 'hypothesis', 'ruff', 'mypy', 'import-linter'],
    },
    entry_points={
        'console_scripts': [
            'tigerbug = tigerbug.cli:main',
        ],
    },
)
