# What the ALOHA's URDF does not say. Joint names, axes, ranges and velocity limits come from
# the URDF (urdf/aloha_vx300s.urdf); this file adds the rest. Both arms share these values.
# Units: arm joints in rad, rad/s^2, rad/s^3; grippers in the stack's normalized unit
# (0 closed, 1 open) per s^2, per s^3.

urdf: urdf/aloha_vx300s.urdf
control_hz: 50.0
cameras: [cam_high, cam_left_wrist, cam_right_wrist]

# ALOHA's start pose (arms raised over the table, wrists tipped down), grippers open.
home:
  waist: 0.0
  shoulder: -0.96
  elbow: 1.16
  forearm_roll: 0.0
  wrist_angle: -0.3
  wrist_rotate: 0.0
  gripper: 1.0

# Acceleration and jerk bounds the stack's motion (ruckig) keeps to. The URDF's velocity
# limit is pi rad/s on every arm joint. The shoulder carries the whole arm (the most inertia),
# the wrist joints the least; these bounds keep well inside what the XM430/XM540 servos can
# do, and let an arm joint reach its top acceleration in about 0.1 s. The gripper bound lets
# it close fully in about 0.3 s, as in ALOHA teleoperation data.
amax:
  waist: 8.0
  shoulder: 6.0
  elbow: 8.0
  forearm_roll: 12.0
  wrist_angle: 12.0
  wrist_rotate: 12.0
  gripper: 60.0
jmax:
  waist: 80.0
  shoulder: 60.0
  elbow: 80.0
  forearm_roll: 150.0
  wrist_angle: 150.0
  wrist_rotate: 150.0
  gripper: 1000.0

# The gripper's unit on each backend, and the values that mean closed (0) and open (1).
# normalized = (native - closed) / (open - closed). See README.md: a wrong mapping here is
# the classic "the gripper keeps opening and closing" bug.
grippers:
  twin:
    unit: m (finger opening, one finger's distance from the gripper centre line)
    closed: 0.021
    open: 0.057
  real:
    unit: rad (Interbotix gripper motor angle, ALOHA puppet arm)
    closed: -0.6213
    open: 1.4910
