"""All health monitors of one robot, fed one observation per control step.

Streams are named `{cam}/rgb`, `{cam}/depth`, `joints` and `link` (the recording's
`/health/{stream}` entities). A stream that fails raises one event of its kind, and one
`sensor_ok` event once it has been fully healthy for `recovered_after_s`; in between it
stays quiet, however often it flickers.
The observation is read by duck typing (stamp, qpos, qvel, cams[cam].source("rgb")/
.rgb_stamp/.source("depth")/.depth_stamp: robots.aloha.interface.Observation), so safety/
needs no stack; a frame's source is its pixels or a callable that makes them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from safety import events as ev
from safety.camera import DepthMonitor, RgbMonitor, StreamMonitor
from safety.config import SafetyConfig
from safety.health import HealthState
from safety.joints import JointMonitor
from safety.link import LinkMonitor


@dataclass
class HealthReport:
    streams: dict[str, HealthState]
    events: list[ev.Event] = field(default_factory=list)

    def rgb(self) -> dict[str, HealthState]:
        return {k[:-4]: s for k, s in self.streams.items() if k.endswith("/rgb")}

    def depth(self) -> dict[str, HealthState]:
        return {k[:-6]: s for k, s in self.streams.items() if k.endswith("/depth")}

    def as_dict(self) -> dict[str, dict]:
        return {k: s.as_dict() for k, s in self.streams.items()}


class HealthMonitor:
    def __init__(
        self,
        cfg: SafetyConfig,
        cams: Sequence[str],
        depth_cams: Sequence[str],
        q_lower: np.ndarray,
        q_upper: np.ndarray,
        v_max: np.ndarray,
        joint_names: list[str] | None = None,
        camera_period_s: float | None = None,
    ) -> None:
        """`camera_period_s`: the cameras' frame period, when the robot knows it (it then
        replaces rgb.period_s and depth.period_s, so the two cannot drift apart)."""
        if camera_period_s is not None:
            if not camera_period_s > 0:
                raise ValueError(f"camera_period_s must be > 0, got {camera_period_s}")
            cfg = dataclasses.replace(
                cfg, rgb=dataclasses.replace(cfg.rgb, period_s=camera_period_s),
                depth=dataclasses.replace(cfg.depth, period_s=camera_period_s))
        unknown = [c for c in depth_cams if c not in cams]
        if unknown:
            raise ValueError(f"depth camera {unknown[0]} is not among the cameras {list(cams)}")
        self.cfg = cfg
        self.cams = list(cams)
        self.depth_cams = list(depth_cams)
        self._rgb = {c: RgbMonitor(f"{c}/rgb", cfg.rgb) for c in self.cams}
        self._depth = {c: DepthMonitor(f"{c}/depth", cfg.depth, c) for c in self.depth_cams}
        self._joints = JointMonitor(cfg.joints, q_lower, q_upper, v_max, joint_names)
        self._link = LinkMonitor(cfg.link)
        all_joints = list(range(len(self._joints.lower)))
        self._motion = {c: _index(cfg.motion_joints.get(c, all_joints)) for c in self.cams}
        self._failed: dict[str, list[float]] = {}  # stream -> [failed at, ok since]

    def update(self, t: float, obs: Any, link: Any | None = None,
               check_frames: bool = False) -> HealthReport:
        """`t`: the robot clock now (robot.now()); `link`: the backend's LinkHealth;
        `check_frames`: check the newest frames' content now (a request may go out)."""
        q = np.asarray(obs.qpos, dtype=np.float64)
        if q.shape != self._joints.lower.shape or not np.isfinite(q).all():
            q = None  # no motion to judge frozen images by (the joint monitor says why)
        streams: dict[str, HealthState] = {}
        for c, mon in self._rgb.items():
            f = obs.cams.get(c)
            streams[mon.name] = self._feed(mon, t, f and f.source("rgb"), f and f.rgb_stamp, q, c,
                                           check_frames)
        for c, mon in self._depth.items():
            f = obs.cams.get(c)
            streams[mon.name] = self._feed(mon, t, f and f.source("depth"), f and f.depth_stamp,
                                           q, c, check_frames)
        streams["joints"] = self._joints.update(obs.stamp, obs.qpos, getattr(obs, "qvel", None))
        streams["link"] = self._link.update(t, obs.stamp, link)
        return HealthReport(streams, self._transitions(t, streams))

    def cameras_due(self, stamp: float, coming: Mapping[str, float]) -> set[str]:
        """The cameras whose frame stamped `stamp` some monitor would check at its
        `check_hz` rate (checks forced at a request are the policy's reads); `coming`:
        {cam: stamp} of a frame of that camera that arrives before it."""
        mons = [*self._rgb.items(), *self._depth.items()]
        return {c for c, mon in mons if mon.would_check(stamp, coming.get(c))}

    def _feed(self, mon: StreamMonitor, t: float, frame: Any, stamp: Any,
              q: np.ndarray | None, cam: str, check_now: bool) -> HealthState:
        stamp = math.nan if stamp is None else float(stamp)
        return mon.update(t, frame, stamp, None if q is None else q[self._motion[cam]],
                          check_now)

    def _transitions(self, t: float, streams: dict[str, HealthState]) -> list[ev.Event]:
        """One event when a stream fails; one when it has been ok for `recovered_after_s`
        without a break (a flickering stream reports once, not at every flicker)."""
        out = []
        for name, s in streams.items():
            rec = self._failed.get(name)
            if rec is None:
                if s.failed:
                    self._failed[name] = [t, math.nan]
                    kind = ev.stream_failed_kind(name, s.cause)
                    out.append(ev.Event(t, kind, f"{name}: {s.reason}"))
                continue
            if not s.ok:
                rec[1] = math.nan
                continue
            if math.isnan(rec[1]):
                rec[1] = t
            if t - rec[1] >= self.cfg.recovered_after_s - 1e-9:
                del self._failed[name]
                out.append(ev.Event(t, ev.SENSOR_OK, f"{name} healthy again, "
                                    f"{rec[1] - rec[0]:.2f} s after it failed"))
        return out


def _index(joints: list[int]) -> slice | np.ndarray:
    """A slice when the joints are contiguous (the usual case: one arm, both arms)."""
    if joints == list(range(joints[0], joints[-1] + 1)):
        return slice(joints[0], joints[-1] + 1)
    return np.asarray(joints)
