from tigerbug_testing import ros_domain, ros_probe  # noqa: F401
