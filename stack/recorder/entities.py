"""The recording's entity paths and timelines (DESIGN.md section 6).

Review layouts, tools and tests read these paths: change them here and only here.
"""

from __future__ import annotations

# Timelines.
STEP = "step"  # control step (sequence)
SIM_TIME = "sim_time"  # seconds: simulated time in the twin, wall time on the real robot

# What the policy saw: each camera capture once, at the step it arrived (cameras run at
# their own rate, 30 Hz on a 50 Hz loop); a dropout is a Clear, so it shows blank.
CAMS = "/cams"


def cam_rgb(cam: str) -> str:
    return f"{CAMS}/{cam}/rgb"


def cam_depth(cam: str) -> str:
    return f"{CAMS}/{cam}/depth"


# Joints at every stage of the pipeline, each a named 14-series.
JOINTS = "/robot/joints"
JOINT_STAGES = ("measured", "policy", "limited", "command")


def joints(stage: str) -> str:
    return f"{JOINTS}/{stage}"


def joint(name: str) -> str:
    """One joint's four stages as a 4-series (measured, policy, limited, command): the same
    values as the stage series, arranged so a plot per joint overlays the stages."""
    return f"{JOINTS}/by_joint/{name}"


# The policy: each new chunk (a tensor [H+1, 14] with its latency) and its routing.
POLICY = "/policy"
CHUNK = "/policy/chunk"
CHUNK_LATENCY = "/policy/chunk/latency_ms"
POLICY_INPUT = "/policy/input"  # the resized images the policy was given, at each request
ROUTING_EXPERTS = "/policy/routing/experts"  # tensor [layer, expert]: tokens routed
ROUTING_TOKENS = "/policy/routing/tokens"  # tensor [layer, token]: 0 skipped, 1 + expert id
ROUTING_MODALITY_SHARE = "/policy/routing/modality_share"  # per layer, share to modality experts
# Every Euler step and draw of each chunk (docs/routing.md), tensors [layer, step, draw, ...]:
ROUTING_TRACE = "/policy/routing/trace"
TRACE_SELECTED = f"{ROUTING_TRACE}/selected"  # int16 [layer, step, draw, k]: token ids, ascending
TRACE_EXPERTS = f"{ROUTING_TRACE}/experts"  # int16 [layer, step, draw, k]: each one's expert
TRACE_GATE = f"{ROUTING_TRACE}/gate"  # float32 [layer, step, draw, k]: pi of that expert
TRACE_SCORES = f"{ROUTING_TRACE}/p"  # float32 [layer, step, draw, L_a]: selection scores
TRACE_Z_MOD = f"{ROUTING_TRACE}/z_mod"  # scalar: the z_mod the chunk was computed with
TRACE_LAYERS = f"{ROUTING_TRACE}/layers"  # static tensor [layer]: DiT indices (0-based)
TRACE_SPLIT = f"{ROUTING_TRACE}/expert_split"  # static [n_general, n_modality]: ids below
# n_general are general experts
# At the episode's end (static): expert usage share per chunk, each column summing to 1.
ROUTING_OVER_TIME = "/policy/routing/over_time"
OVER_TIME_LAYERS = f"{ROUTING_OVER_TIME}/per_layer"  # [layer, expert, chunk]
OVER_TIME_ALL = f"{ROUTING_OVER_TIME}/all"  # [expert, chunk], over all CoRE layers


def policy_input_rgb(cam: str) -> str:
    return f"{POLICY_INPUT}/{cam}/rgb"


# Health and safety.
HEALTH = "/health"
Z_MOD = "/health/z_mod"


def health(sensor: str) -> str:
    """A sensor's score (a series) and its state (a state-timeline lane)."""
    return f"{HEALTH}/{sensor}"


SAFETY_EVENTS = "/safety/events"

# The loop on the wall clock: how late each control step began (ms).
LOOP_LATENESS = "/loop/lateness_ms"

# Twin ground truth.
TWIN = "/twin"
CLOTH = "/twin/cloth"
SUBGOALS = "/twin/subgoals"


def twin_object(name: str) -> str:
    return f"{TWIN}/objects/{name}"


def subgoal(name: str) -> str:
    return f"{SUBGOALS}/{name}"


# The 3D robot and the chunk's proposed gripper paths.
WORLD = "/world"
ROBOT = "/world/robot"
CHUNK_PATHS = "/world/chunk"


def body(name: str) -> str:
    """One body of the robot scene, posed in the world frame (the hierarchy stays flat)."""
    return f"{ROBOT}/{name.replace('/', '_')}"


# The episode's metadata (static).
META = "/meta"
META_CONFIG = "/meta/config"
META_SUMMARY = "/meta/summary"
