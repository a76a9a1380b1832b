# Sample parameters of the tigerbug_teleop nodes (declared names; defaults unless commented).
teleop_keyboard:
  ros__parameters:
    cmd_vel_stamped: false        # (the old name `stamped` still works)
    linear_speed: 0.05
    angular_speed: 0.3
teleop_joy:
  ros__parameters:
    mapping: xbox                 # xbox | f710 | ps4 (config/joy_<name>.yaml) or a path
    cmd_vel_stamped: false
    max_linear_speed: 0.1
    max_angular_speed: 0.6
