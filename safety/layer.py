"""The safety layer as the run loop sees it: one call per control step.

    safety = SafetyLayer(cfg, cams, depth_cams, lower, upper, v_max)
    every step:   d = safety.step(robot.now(), obs, robot.link(), ChunkStatus(...))
                  d.z_mod, d.usable_depth  -> what the policy may get
                  d.mode                   -> run | hold | abort | estop
                  d.health, d.events       -> recording and summary
    new chunk:    c = safety.check_chunk(t, actions); execute it only if c.ok
    e-stop:       safety.estop(t, reason)

Order within a step: monitors -> z_mod -> supervisor, so a stream judged unusable at
this step already holds the robot at this step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from safety import events as ev
from safety.config import SafetyConfig
from safety.health import HealthState
from safety.monitor import HealthMonitor
from safety.supervisor import ChunkCheck, ChunkStatus, Decision, Supervisor
from safety.zmod import ZMod


@dataclass
class StepSafety:
    z_mod: int
    usable_depth: list[str]  # cameras whose depth the policy may get (all or none by default)
    decision: Decision
    health: dict[str, HealthState] = field(default_factory=dict)
    events: list[ev.Event] = field(default_factory=list)  # monitors, z_mod, supervisor

    @property
    def mode(self) -> str:
        return self.decision.mode

    @property
    def hold(self) -> bool:
        return self.decision.hold


class SafetyLayer:
    def __init__(
        self,
        cfg: SafetyConfig,
        cams: Sequence[str],
        depth_cams: Sequence[str],
        q_lower: np.ndarray,
        q_upper: np.ndarray,
        v_max: np.ndarray,
        use_depth: bool = True,
        joint_names: list[str] | None = None,
        camera_period_s: float | None = None,
    ) -> None:
        """`cams`: the cameras the policy needs; `depth_cams`: those whose depth it uses;
        `camera_period_s`: the cameras' frame period if the robot config knows it."""
        depth_cams = list(depth_cams) if use_depth else []
        self.monitors = HealthMonitor(cfg, cams, depth_cams, q_lower, q_upper, v_max,
                                      joint_names, camera_period_s)
        self.zmod = ZMod(cfg.zmod, depth_cams, enabled=use_depth)
        self.supervisor = Supervisor(cfg.supervisor)
        self.history: list[ev.Event] = []

    def step(self, t: float, obs: Any, link: Any | None = None,
             chunk: ChunkStatus | None = None, check_frames: bool = False) -> StepSafety:
        """`check_frames`: the policy may be given this step's frames: check them now."""
        report = self.monitors.update(t, obs, link, check_frames)
        events = list(report.events)
        events += self.zmod.update(t, report.depth())
        s = report.streams
        decision = self.supervisor.step(t, report.rgb(), s["joints"], s["link"],
                                        chunk or ChunkStatus())
        events += decision.events
        self.history += events
        return StepSafety(self.zmod.z, list(self.zmod.usable), decision, dict(s), events)

    def cameras_due(self, stamp: float, coming: Mapping[str, float]) -> set[str]:
        """The cameras whose frame stamped `stamp` the monitors would check (`coming`:
        {cam: stamp} of frames that arrive before it)."""
        return self.monitors.cameras_due(stamp, coming)

    def check_chunk(self, t: float, actions: np.ndarray) -> ChunkCheck:
        c = self.supervisor.check_chunk(t, actions)
        self.history += c.events
        return c

    def estop(self, t: float, reason: str = "e-stop pressed") -> list[ev.Event]:
        out = self.supervisor.estop(t, reason)
        self.history += out
        return out

    def clear_estop(self, t: float) -> list[ev.Event]:
        out = self.supervisor.clear_estop(t)
        self.history += out
        return out
