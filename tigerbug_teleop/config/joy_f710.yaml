# Logitech F710 with its switch on D (DirectInput; on X it is an Xbox pad: joy_xbox.yaml).
# Axes: 0 left x, 1 left y, 2 right x, 3 right y, 4/5 d-pad.
# Buttons: 0 X, 1 A, 2 B, 3 Y, 4 LB, 5 RB, 6 LT, 7 RT, 8 Back, 9 Start, 10 left stick, 11 right stick.
name: f710
axes:
  linear_x: {axis: 1, scale: 1.0}
  linear_y: {axis: 0, scale: 1.0}
  angular_z: {axis: 2, scale: 1.0}
  body_x: {axis: 1, scale: 1.0}
  body_y: {axis: 0, scale: 1.0}
  body_roll: {axis: 2, scale: -1.0}
  body_pitch: {axis: 3, scale: -1.0}
buttons:
  deadman: 4      # LB
  turbo: 5        # RB
  posture: 1      # A
  neutral: 2      # B
  home: 0         # X
  gait: 3         # Y
  sit: 8          # Back
  stand: 9        # Start
