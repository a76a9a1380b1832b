# Xbox 360 / One / Series pads (Linux xpad driver, ROS 2 `joy` joy_node), and the Logitech F710 with
# its switch on X (XInput). Axes: 0 left x, 1 left y, 2 LT, 3 right x, 4 right y, 5 RT, 6/7 d-pad.
# Buttons: 0 A, 1 B, 2 X, 3 Y, 4 LB, 5 RB, 6 Back, 7 Start, 8 Guide, 9 left stick, 10 right stick.
name: xbox
axes:
  linear_x: {axis: 1, scale: 1.0}     # left stick up: forward
  linear_y: {axis: 0, scale: 1.0}     # left stick left: sideways left
  angular_z: {axis: 3, scale: 1.0}    # right stick left: turn left
  body_x: {axis: 1, scale: 1.0}       # with posture held: left stick moves the body
  body_y: {axis: 0, scale: 1.0}
  body_roll: {axis: 3, scale: -1.0}   # right stick left: lean left
  body_pitch: {axis: 4, scale: -1.0}  # right stick up: nose down
buttons:
  deadman: 4      # LB: hold to move
  turbo: 5        # RB
  posture: 0      # A: hold (with LB) to place the body with the sticks
  neutral: 1      # B: body back to neutral
  home: 2         # X: legs home
  gait: 3         # Y: next gait (tripod, ripple, wave, free)
  sit: 6          # Back
  stand: 7        # Start
