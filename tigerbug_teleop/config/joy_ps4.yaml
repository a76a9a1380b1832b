# Sony DualShock 4 (Linux hid-playstation / hid-sony, ROS 2 `joy` joy_node).
# Axes: 0 left x, 1 left y, 2 L2, 3 right x, 4 right y, 5 R2, 6/7 d-pad.
# Buttons: 0 cross, 1 circle, 2 triangle, 3 square, 4 L1, 5 R1, 6 L2, 7 R2, 8 share, 9 options,
# 10 PS, 11 left stick, 12 right stick.
name: ps4
axes:
  linear_x: {axis: 1, scale: 1.0}
  linear_y: {axis: 0, scale: 1.0}
  angular_z: {axis: 3, scale: 1.0}
  body_x: {axis: 1, scale: 1.0}
  body_y: {axis: 0, scale: 1.0}
  body_roll: {axis: 3, scale: -1.0}
  body_pitch: {axis: 4, scale: -1.0}
buttons:
  deadman: 4      # L1
  turbo: 5        # R1
  posture: 0      # cross
  neutral: 1      # circle
  home: 3         # square
  gait: 2         # triangle
  sit: 8          # share
  stand: 9        # options
