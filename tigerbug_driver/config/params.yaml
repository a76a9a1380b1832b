# Sample parameters of the tigerbug_driver nodes (declared names; defaults unless commented).
ssc32_driver:
  ros__parameters:
    port: /dev/ttyUSB0
    baud: 115200
    calibration: ''               # '' = the shipped config/calibration.yaml (thesis Tables B1/B2)
    on_exit: hold                 # hold | relax
state_publisher:
  ros__parameters:
    publish_frequency: 20.0       # Hz, most /tf messages per second
virtual_tigerbug:
  ros__parameters:
    slope_pitch: 0.0              # rad
    imu_rate_hz: 50.0
