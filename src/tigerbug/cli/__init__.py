"""The `tigerbug` command and the tools behind it (the tools layer).

    tigerbug.cli.main        argument parsing of `tigerbug` (the console script: ``tigerbug.cli:main``)
    tigerbug.cli.supervisor  `tigerbug up`: the node graph, each node its own process
    tigerbug.cli.record      `tigerbug record`: topics to a rosbag2 bag (rosbags, rclpy)
    tigerbug.cli.report      `tigerbug report`: plots and a summary of a bag (rosbags, matplotlib)
    tigerbug.cli.demo        `tigerbug demo`: the virtual TigerBug walks a course, recorded and reported

Layering: the tools may import the core library (``tigerbug``) and the ROS glue (``tigerbug.ros``);
neither of those imports the tools. rclpy is imported inside the functions that run a node.
"""
from .main import main

__all__ = ['main']
