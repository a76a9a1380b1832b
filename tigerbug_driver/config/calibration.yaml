# TigerBug SSC-32 calibration (thesis Appendix B).
# Eq. B1: pulse_us = centre_us + offset_us + direction * pwm_per_rad * angle_rad,
# angle clamped to the joint limits (Table 1; override per joint with min_rad/max_rad),
# pulse clamped to min_us..max_us (Table B2). channel = SSC-32 pin (Table B1).
pwm_per_rad: 286.48
joints:
  leg1_hip:    {channel:  0, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg1_knee:   {channel:  1, centre_us: 1470, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg1_ankle:  {channel: 10, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg2_hip:    {channel: 17, centre_us: 1470, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg2_knee:   {channel: 18, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg2_ankle:  {channel: 19, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg3_hip:    {channel: 20, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg3_knee:   {channel: 21, centre_us: 1475, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg3_ankle:  {channel: 22, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg4_hip:    {channel: 23, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg4_knee:   {channel: 24, centre_us: 1475, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg4_ankle:  {channel: 25, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg5_hip:    {channel:  6, centre_us: 1570, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg5_knee:   {channel:  7, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg5_ankle:  {channel:  8, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg6_hip:    {channel:  3, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg6_knee:   {channel:  4, centre_us: 1475, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
  leg6_ankle:  {channel:  5, centre_us: 1500, min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}
