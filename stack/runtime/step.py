"""What one control step produced; the run loop hands it to subscribers (recorder, summary)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robots.aloha.interface import Observation
from safety.events import Event


@dataclass
class ChunkEvent:
    """A new chunk the policy produced at this step."""

    actions: np.ndarray  # float32[H+1, 14], absolute joint targets for steps t_obs ... t_obs+H
    obs_step: int  # the control step whose observation it was computed from
    usable_step: int  # the first step at which the executor may use it
    latency_s: float  # inference latency (simulated or measured)
    routing: list[dict[str, Any]] = field(default_factory=list)  # DESIGN.md section 8
    # every Euler step's and draw's routing, when the policy was asked for it (policy/README)
    routing_trace: dict[str, Any] | None = None


@dataclass
class StepRecord:
    step: int
    t: float  # episode time (s): the twin's sim time; on hardware, wall time since step 0
    obs: Observation
    q_measured: np.ndarray  # [14]
    q_policy: np.ndarray  # [14] the blended chunk's target for this step
    q_limited: np.ndarray  # [14] after the mink limits filter
    q_command: np.ndarray  # [14] after ruckig and the guard: what was sent
    z_mod: int
    chunk: ChunkEvent | None = None
    health: dict[str, dict[str, Any]] = field(default_factory=dict)  # sensor -> {state, score}
    events: list[Event] = field(default_factory=list)  # DESIGN.md section 10 kinds
    ground_truth: dict[str, np.ndarray] = field(default_factory=dict)  # twin only
    subgoals: dict[str, bool] = field(default_factory=dict)
    policy_input: dict[str, Any] | None = None  # what the policy saw (resized images), if called
    request_z_mod: int | None = None  # the z_mod that request was sent with
    holding: bool = False  # the executor held the robot (safe hold) at this step
    lateness_s: float | None = None  # wall clock: how late this step began (None: sim time)
    # The robot's clock at step 0: the frames' stamps are on that clock (t + clock_origin),
    # not the episode's (0 in the twin; a robot's monotonic clock counts from its boot).
    clock_origin: float = 0.0


class StepSubscriber:
    """Anything the run loop hands each step to."""

    def start(self, meta: dict[str, Any]) -> None:  # episode metadata: config, seed, policy, ...
        pass

    def on_step(self, rec: StepRecord) -> None:
        pass

    def finish(self, summary: dict[str, Any]) -> None:
        pass

    def cameras_due(self, stamp: float, coming: Mapping[str, float]) -> set[str]:
        """The cameras whose frame stamped `stamp` `on_step` would read the pixels of
        (`coming`: {cam: stamp} of frames that arrive before it): a twin on the wall
        clock draws those ahead (stack/runtime/frame_plan.py)."""
        return set()
