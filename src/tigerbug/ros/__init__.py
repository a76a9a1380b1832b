"""The thin ROS glue the TigerBug nodes share (parameters, diagnostics, node main loop), and the
ROS-free helpers about a ROS installation (``ament``: find executables and share directories the way
`ros2 run` does; ``domain``: lease a ROS_DOMAIN_ID of one's own).

This subpackage and the tools layer (``tigerbug.cli``) are the only parts of ``tigerbug`` that import
rclpy or ROS message packages; the core library (everything else in ``tigerbug``) imports neither,
so it stays importable and testable without ROS (a contract checked by the test suite).
"""
