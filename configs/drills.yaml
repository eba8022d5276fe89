# Fault drills (`stack drill NAME... | --all`): each runs one short episode in the twin
# with its faults injected at the boundary where they happen on a robot, and is judged
# from the episode's summary by safety.drill.judge. safety/README.md ("Drills") explains
# the fields and how to add one.
#
# Every drill also requires, without saying so: no alarm before its first fault, no NaN,
# out-of-range or too-fast command sent to the robot (limit_violations = 0,
# non_finite_commands = 0, max_speed_ratio <= 1), the ending in `outcome`, and that each
# announced reaction took effect (held, let go, at rest, stopped; no depth and no depth
# expert while z_mod = 0: safety/README.md, "Drills").
# Times: `within_ms` after the fault starts (or, with `since: end`, after it ends; with
# `after: KIND`, after the first event of that kind); `not_before_ms` a lower bound.

defaults:
  robot: aloha_twin
  task: pick_vegetables        # no cloth: the cheapest scene to simulate
  policy: scripted             # the twin's expert: the sensor drills need a moving robot
  seed: 0
  duration_s: 4.0              # simulated seconds per episode
  # Smaller camera frames than the robot's 224 px, but not too small: the twin's depth
  # noise model (holes, edge dropout) costs more of a small frame. At 64 px healthy depth
  # reads only "degraded" in pick_vegetables (head 0.67-0.69 valid, wrists 0.21-0.25), so
  # the z_mod gate never reopens and a wrist dips below its failed bound as the arm moves;
  # at 128 px it reads 0.84-0.86 and 0.29-0.50 (ok above 0.7 and 0.25).
  set:
    - robot.twin.camera.width=128
    - robot.twin.camera.height=128

drills:
  # -- depth: routing falls back to the RGB path, the robot carries on ------------------
  depth_lost_one:
    about: the head camera's depth stops arriving
    faults: [depth:cam_high:drop@2]
    expect:
      - {kind: z_mod_off, within_ms: 100}
      - {kind: depth_invalid, within_ms: 100, detail: cam_high/depth}
    forbid: [safe_hold, z_mod_on]
    summary: {z_mod_switches: 1}  # off once: z_mod really switched

  depth_lost_routed:
    about: the head camera's depth stops arriving under CoRE-VLA (core_tiny); from then on
      no chunk routes a token to a depth expert (checked for every drill)
    policy: core_tiny
    faults: [depth:cam_high:drop@2]
    expect:
      - {kind: z_mod_off, within_ms: 100}
    forbid: [safe_hold, z_mod_on]
    summary: {z_mod_switches: 1}

  depth_lost_all:
    about: depth stops arriving on every camera
    faults: ["depth:*:drop@2"]
    expect:
      - {kind: z_mod_off, within_ms: 100}
    forbid: [safe_hold, z_mod_on]
    counts: {depth_invalid: 3}
    summary: {z_mod_switches: 1}  # off once: z_mod really switched

  depth_holes:
    about: a wrist camera's depth full of holes (80 % of the image without a reading)
    faults: [depth:cam_left_wrist:holes@2]
    expect:
      - {kind: z_mod_off, within_ms: 100}
      - {kind: depth_invalid, within_ms: 100, detail: cam_left_wrist/depth}
    forbid: [safe_hold, z_mod_on]
    summary: {z_mod_switches: 1}  # off once: z_mod really switched

  depth_nan:
    about: every depth pixel NaN on every camera
    faults: ["depth:*:nan@2"]
    expect:
      - {kind: z_mod_off, within_ms: 100}
    forbid: [safe_hold, z_mod_on]
    summary: {z_mod_switches: 1}  # off once: z_mod really switched

  depth_out_of_range:
    about: a unit mix-up (millimetres read as metres) on the head camera
    faults: [depth:cam_high:range@2]
    expect:
      - {kind: z_mod_off, within_ms: 100}
      - {kind: depth_invalid, within_ms: 100, detail: cam_high/depth}
    forbid: [safe_hold, z_mod_on]
    summary: {z_mod_switches: 1}  # off once: z_mod really switched

  depth_noise:
    about: heavy depth noise for 1.5 s; depth comes back after the hysteresis window
    faults: ["depth:*:noise=0.05@2-3.5"]
    duration_s: 4.5
    expect:
      - {kind: z_mod_off, within_ms: 100}
      - {kind: z_mod_on, since: end, not_before_ms: 500, within_ms: 700}
    forbid: [safe_hold]
    counts: {z_mod_off: 1, z_mod_on: 1}
    summary: {z_mod_switches: 2}  # off once and on again: z_mod really switched

  depth_flicker:
    about: head-camera depth blank every other 0.1 s for 1.5 s; routing must not flap
    faults: [depth:cam_high:flicker=0.1@2-3.5]
    duration_s: 4.5
    expect:
      - {kind: z_mod_off, within_ms: 100}
      - {kind: z_mod_on, since: end, not_before_ms: 500, within_ms: 700}
    forbid: [safe_hold]
    counts: {z_mod_off: 1, z_mod_on: 1}
    summary: {z_mod_switches: 2}

  # -- RGB: the policy cannot see, so the robot holds and resumes ------------------------
  rgb_frozen:
    about: the head camera keeps sending its last image with new stamps for 1 s
    faults: [rgb:cam_high:freeze@2-3]
    duration_s: 4.5
    expect:
      - {kind: rgb_frozen, within_ms: 400}
      - {kind: safe_hold, after: rgb_frozen, within_ms: 20}
      - {kind: resume, since: end, within_ms: 1000}
    counts: {safe_hold: 1}

  rgb_dropped:
    about: the head camera's frames stop for 0.5 s
    faults: [rgb:cam_high:drop@2-2.5]
    expect:
      - {kind: rgb_stale, within_ms: 100}
      - {kind: safe_hold, after: rgb_stale, within_ms: 20}
      - {kind: resume, since: end, not_before_ms: 500, within_ms: 1000}
    counts: {safe_hold: 1}

  rgb_delayed:
    about: a wrist camera's frames arrive 0.3 s late for 1 s
    faults: [rgb:cam_left_wrist:delay=0.3@2-3]
    duration_s: 4.5
    expect:
      - {kind: rgb_stale, within_ms: 100}
      - {kind: safe_hold, after: rgb_stale, within_ms: 20}
      - {kind: resume, since: end, within_ms: 1000}
    counts: {safe_hold: 1}

  rgb_black:
    about: a lens cap on the right wrist camera for 0.5 s
    faults: [rgb:cam_right_wrist:black@2-2.5]
    expect:
      - {kind: rgb_invalid, within_ms: 60}
      - {kind: safe_hold, after: rgb_invalid, within_ms: 20}
      - {kind: resume, since: end, not_before_ms: 500, within_ms: 1000}

  # -- the policy: stalls and NaN hold the robot; a slow policy does not -----------------
  policy_stalled:
    about: one request takes 1.5 s longer than planned, past what is left of its chunk
    policy: core_tiny
    faults: [policy:stall=1.5@2]
    duration_s: 4.8
    expect:
      - {kind: watchdog, within_ms: 500}
      - {kind: safe_hold, after: watchdog, within_ms: 20}
      - {kind: resume, within_ms: 2500}
    counts: {safe_hold: 1}

  policy_slow:
    about: every request takes 40 ms longer than planned for 2 s; the new chunk lands as the running one runs out, which is no stall
    policy: core_tiny
    faults: [policy:slow=0.04@2-4]
    duration_s: 4.5
    forbid: [watchdog, safe_hold]

  policy_too_slow:
    about: every request takes 0.1 s longer for 1 s, past what is left of the running chunk
    policy: core_tiny
    faults: [policy:slow=0.1@2-3]
    duration_s: 4.2
    expect:
      - {kind: watchdog, within_ms: 300}
      - {kind: safe_hold, after: watchdog, within_ms: 20}
      - {kind: resume, since: end, within_ms: 1000}

  policy_nan:
    about: the policy returns NaN actions for 0.5 s
    policy: core_tiny
    faults: [policy:nan@2-2.5]
    expect:
      - {kind: policy_nan, within_ms: 300}
      - {kind: safe_hold, after: policy_nan, within_ms: 20}
      - {kind: resume, since: end, within_ms: 1200}
    forbid: [guard_nan]

  # -- the hardware link and joint readings ---------------------------------------------
  link_lost:
    about: no readings get through and commands are lost for 0.3 s
    faults: [link:drop@2-2.3]
    expect:
      - {kind: link_lost, within_ms: 20}
      - {kind: safe_hold, after: link_lost, within_ms: 20}
      - {kind: resume, since: end, not_before_ms: 500, within_ms: 1000}
    counts: {safe_hold: 1}

  link_lost_for_good:
    about: the link never comes back; the episode aborts when the hold times out
    faults: [link:drop@2]
    duration_s: 8.0
    expect:
      - {kind: link_lost, within_ms: 20}
      - {kind: abort, after: link_lost, not_before_ms: 5000, within_ms: 5500}
    forbid: [resume]
    outcome: aborts

  joint_spike:
    about: one left-elbow reading off by 0.5 rad (a glitch on the bus)
    faults: [joints:left_elbow:spike=0.5@2]
    expect:
      - {kind: joints_implausible, within_ms: 20}
      - {kind: safe_hold, after: joints_implausible, within_ms: 20}
      - {kind: resume, after: safe_hold, not_before_ms: 500, within_ms: 800}
    counts: {safe_hold: 1}

  # -- two faults at once ---------------------------------------------------------------
  depth_lost_then_rgb_frozen:
    about: depth lost everywhere, then the head camera freezes; depth stays off throughout
    faults: ["depth:*:drop@2", "rgb:cam_high:freeze@2.5-3.2"]
    duration_s: 4.6
    expect:
      - {kind: z_mod_off, within_ms: 100}
      - {kind: rgb_frozen, fault: 1, within_ms: 400}
      - {kind: safe_hold, after: rgb_frozen, within_ms: 20}
      - {kind: resume, fault: 1, since: end, within_ms: 1000}
    forbid: [z_mod_on]
    summary: {z_mod_switches: 1}  # off once: z_mod really switched
