# The executor: chunk scheduling -> blending -> mink limits -> ruckig -> guard.
# Every key can be overridden with --set, e.g. --set executor.strategy=open_loop
# --set executor.latency.seconds=0.3
strategy: rtc            # open_loop | temporal_ensemble | rtc
mode: joint              # joint (14 joint targets) | ee (a pose per gripper, see README)
replan: auto             # steps between chunk requests; auto: half the policy's chunk (8 for 17 rows, 25 for 50)
min_remaining: 2         # also ask when fewer steps than this are left in the newest chunk
ensemble_decay: 0.01     # temporal ensembling (ACT): w_i = exp(-m i), i = 0 the oldest chunk

rtc:
  schedule: exp          # prefix weights after the frozen steps: exp (paper) | linear | hard
  max_guidance_weight: 5.0

latency:
  seconds: 0.1           # simulated inference delay, or "auto" (median of warm-up calls)
  jitter_s: 0.0          # extra seeded delay in [0, jitter_s]: chunks later than planned
  warmup_calls: 3

limits:
  posture_cost: 1.0
  damping: 1.0e-6
  range_margin: 0.02     # rad kept inside each arm joint's range
  range_gain: 0.5        # share of the gap to a range bound that may close per step
  velocity_scale: 0.95   # of the robot description's vmax
  collision:
    enabled: true
    pairs: [[left_arm, right_arm], [left_arm, table], [right_arm, table]]
    table_geoms: [table]
    min_distance: 0.03   # m the arms keep from each other
    table_min_distance: 0.001  # m from the table: the fold grasp has the finger tips 2 mm above it
    detection_distance: 0.10       # m: margin + the most a link closes in one step (~7 cm)
    table_detection_distance: 0.08 # m: the same for the table (its margin is 1 mm)
    gain: 0.5            # share of the gap above min_distance that may close per step
  ee:
    frames: [left/gripper_link, right/gripper_link]
    position_cost: 1.0
    orientation_cost: 0.5
    posture_cost: 1.0e-3

smoothing:               # ruckig, as fractions of the description's vmax, amax, jmax
  velocity_scale: 0.9
  acceleration_scale: 1.0
  jerk_scale: 1.0

guard:
  range_tolerance: 1.0e-6
  rate_tolerance: 0.02   # share over vmax / amax still accepted
  check_acceleration: true
