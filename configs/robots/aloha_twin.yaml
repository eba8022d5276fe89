# The ALOHA's MuJoCo twin (twin/): the same joints, ranges and cameras as the real robot
# (robots/aloha/description.yaml), on simulated time.
backend: twin
control_hz: 50.0
cameras: [cam_high, cam_left_wrist, cam_right_wrist]
twin:
  # s; the control period (0.02 s) must be a multiple of it. 5 ms: the fold's physics
  # 1.3x faster than 4 ms (and 4 ms than 2 ms) with the scripted experts and the shipped
  # fold policy unchanged within their intervals (twin/README.md, "Physics step").
  physics_dt: 0.005
  # Still objects (the cloth at rest, vegetables on the table) leave the physics until
  # something awake touches them: the fold's physics ~1.6x faster, the experts' success
  # unchanged within its intervals (twin/README.md, "Sleeping").
  sleep: true
  camera:
    width: 224
    height: 224
    rate_hz: 30.0          # ALOHA's cameras run at 30 frames per second
    depth: true
    # Draw on the cameras' own thread beside the loop (twin/sensors.py; for --realtime):
    # frames then arrive after their drawing time, as a real camera's do, and only the
    # cameras the loop will read at a capture are drawn (stack/runtime/frame_plan.py).
    # Off by default: the thread's drawing time (31 ms a capture idle, about 100 ms at
    # load 8-12 on this 2-core VM) holds the frames' stamps past the monitors' 83 ms
    # staleness bound now and then: three safe holds in an idle fold episode, none
    # without it (twin/README.md, "Measured", "The second core", round 3).
    own_thread: false
  depth_noise:
    model: camera          # clean | camera (holes, edge noise, quantization) | pseudo
    params: {}             # twin.depth_noise.DepthNoise fields, e.g. {axial_noise: 0.004}
  scripted_horizon: 16     # the scripted policy's chunk: 17 targets (t .. t + 16 steps)
  # Scene variation drawn at each reset (configs/scenes.yaml: none | train | eval; --scene):
  # none keeps the scene as drawn (stack run/eval); stack demos asks for train.
  scene: none
