"""The thin rclpy glue the TigerBug nodes share (parameters, diagnostics, node main loop).

This subpackage is the only part of the core that imports rclpy; nothing else in ``tigerbug``
imports it, so the core library stays importable and testable without ROS.
"""
