# Sample parameters of the tigerbug_control nodes (every name here is a declared parameter; the
# values are the defaults unless a comment says otherwise). Use: tigerbug up --params FILE, or
# ros2 run tigerbug_control gait_controller --ros-args --params-file FILE. Plain node-name keys
# work under `tigerbug up --namespace` too.
gait_controller:
  ros__parameters:
    gait: tripod                  # tripod | ripple | wave | free
    rate_hz: 50.0
    cmd_vel_timeout: 0.5          # s without cmd_vel: stop walking, keep standing
    cmd_vel_stamped: false        # true: cmd_vel is geometry_msgs/TwistStamped (Nav2, ros2_control)
    cmd_vel_max_age: 0.5          # s: an older TwistStamped is refused
    max_linear_speed: 0.15        # m/s
    max_angular_speed: 0.6        # rad/s
    foot_height: 0.03             # m
    odom_frame: odom
    base_frame: base_link
    publish_tf: true              # odom -> base_link on /tf from the leg odometry
    odom_linear_noise: 0.05       # m per sqrt(m) walked
posture_controller:
  ros__parameters:
    leveling: true
    imu_mount_yaw: 0.0            # rad: an IMU frame not in the URDF, mounted rotated
