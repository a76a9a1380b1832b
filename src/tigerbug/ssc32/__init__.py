"""The Lynxmotion SSC-32 servo controller (thesis 2.2.2, Appendix B): protocol, calibration, link.

- ``protocol``    the board's ASCII commands (group moves, queries, power-down) and its replies
- ``calibration`` joint angle <-> pulse width (Equation B1, Tables B1/B2, Table 1 limits), YAML
- ``link``        one serial connection: connect sequence, VER check, timed writes, queries
- ``driver``      the driver's serial thread: newest targets -> group moves, read-back, faults
- ``firmware``    the board's firmware as a pure model on an injected clock: parser, moves, replies
- ``emulator``    a software SSC-32 behind a pseudo-terminal: the firmware plus the pty transport
- ``faults``      the emulator's fault injection (lost, garbled and delayed bytes)

Reference: the repository's docs/ssc32.md (the § numbers in comments refer to it). No ROS imports here.
"""
