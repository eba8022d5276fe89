# The real ALOHA (two ViperX 300 arms, three cameras) through a driver adapter.
# With no driver and device set, `stack run --robot aloha_real` stops with one clear line.
# See robots/aloha/README.md, "Real hardware", for writing and configuring a driver.
backend: real
control_hz: 50.0
cameras: [cam_high, cam_left_wrist, cam_right_wrist]
real:
  driver: ""        # package.module:ClassName of your Driver adapter (robots/aloha/driver.py)
  device: ""        # what it opens, e.g. /dev/ttyDXL_puppet_left or a ROS namespace
  driver_args: {}   # extra keyword arguments for the adapter
  open_timeout_s: 10.0
  reply_timeout_s: 0.05
  link_timeout_s: 0.2
  max_step_slack: 1.5
  gripper: null     # this robot's calibration {closed: rad, open: rad}; null = the description's
