"""The loop's view of safety: it feeds safety/ what the loop knows and carries out its
decisions on the executor.

Three names, three things: safety's `Supervisor` decides (hold, resume, abort);
safety's `SafetyLayer` runs monitors -> z_mod -> supervisor once a step (plain logic);
`LoopSafety` here turns the layer's decision into executor calls: a safe hold (brake
to rest through ruckig, grippers kept), a resume (drop chunks from before the hold,
ask for a fresh one), an abort. Events come from one source each: the supervisor's
hold/resume events are the ones recorded, not the executor's echo of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from robots.aloha.config import RobotConfig
from robots.aloha.description import AlohaDescription
from robots.aloha.interface import LinkHealth, Observation
from safety.config import SafetyConfig
from safety.events import Event
from safety.layer import SafetyLayer
from safety.supervisor import ChunkStatus
from stack.executor import ExecStep, Executor
from stack.runtime.step import ChunkEvent

if TYPE_CHECKING:  # the face's type only: importing policy/ loads torch
    from policy.face import PolicyFace


@dataclass
class SafetyVerdict:
    """What safety decided at one step, as the loop acts on it."""

    z_mod: int
    depth_cams: list[str] = field(default_factory=list)  # cameras whose depth the policy gets
    health: dict[str, dict[str, Any]] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    hold: bool = False  # the robot must not follow the policy this step
    probe_policy: bool = False  # held for a policy cause: keep asking, a good chunk clears it
    resumed: bool = False
    abort: str = ""


class LoopSafety:
    def __init__(self, layer: SafetyLayer) -> None:
        self.layer = layer
        self._steps_left: int | None = None  # of the running chunk, None before the first
        self._running = False

    @classmethod
    def build(cls, cfg: SafetyConfig, policy: PolicyFace, description: AlohaDescription,
              robot_cfg: RobotConfig, depth_enabled: bool) -> LoopSafety:
        cams = tuple(policy.cameras or robot_cfg.cameras)
        has_depth = robot_cfg.backend != "twin" or robot_cfg.twin.camera.depth
        layer = SafetyLayer(
            cfg, cams, cams, description.lo, description.hi, description.vmax,
            use_depth=depth_enabled and policy.uses_depth and has_depth,
            joint_names=list(description.joint_names),
            camera_period_s=robot_cfg.camera_period_s,
        )  # fmt: skip
        return cls(layer)

    def observe(self, t: float, obs: Observation, link: LinkHealth,
                pending_since: float | None, executor: Executor,
                check_frames: bool = False) -> SafetyVerdict:
        """Health, z_mod and the supervisor's decision for this step, carried out;
        `check_frames`: a request may go out with this step's frames (check them all)."""
        s = self.layer.step(t, obs, link, ChunkStatus(self._steps_left, pending_since),
                            check_frames)
        d = s.decision
        if d.hold and not executor.holding:
            executor.safe_hold(d.mode, t)
        if d.resumed:
            executor.resume(t)
            self._running, self._steps_left = False, None  # wait for the fresh chunk
        return SafetyVerdict(
            z_mod=int(s.z_mod), depth_cams=list(s.usable_depth),
            health={k: v.as_dict() for k, v in s.health.items()},
            events=list(s.events), hold=d.hold and not d.resumed,
            probe_policy=d.probe_policy, resumed=d.resumed, abort=d.abort_reason,
        )  # fmt: skip

    def cameras_due(self, stamp: float, coming: Mapping[str, float]) -> set[str]:
        """The cameras whose frame stamped `stamp` the monitors would check (a FrameReader)."""
        return self.layer.cameras_due(stamp, coming)

    def accept_chunk(self, chunk: ChunkEvent, t: float) -> tuple[bool, list[Event]]:
        """Check a chunk before the executor may run it (NaN/Inf: rejected, hold)."""
        c = self.layer.check_chunk(t, np.asarray(chunk.actions))
        return c.ok, list(c.events)

    def chunk_started(self) -> None:
        """A chunk was handed to the executor: from now on the watchdog watches it. What
        the previous chunk had left no longer counts (this step runs the new one)."""
        self._running, self._steps_left = True, None

    def executed(self, exec_step: ExecStep) -> None:
        """What is left of the running chunk from the next step on, for its watchdog."""
        self._steps_left = int(exec_step.chunk_left) if self._running else None
