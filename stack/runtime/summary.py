"""An episode's `summary.json` (DESIGN.md section 5) and the audit of what was sent.

`summarize()` makes the summary after the loop from what its subscribers collected:
the `EventLog` (events, z_mod, holds, what the policy was sent) and the `CommandAudit`.

The audit is independent of the guard: it checks every command the robot received
against the description's ranges and velocity limits, so `limit_violations` is a
measurement, not the guard's own opinion of itself.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from robots.aloha.description import ARM_INDEX, AlohaDescription
from robots.aloha.interface import Score
from stack.executor import Executor
from stack.runtime import process
from stack.runtime.step import StepRecord, StepSubscriber

ARM_JOINTS = list(ARM_INDEX)  # the grippers keep squeezing in a hold


class CommandAudit(StepSubscriber):
    """Counts commands outside the ranges or faster than the velocity limits."""

    def __init__(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        vmax: np.ndarray,
        dt: float,
        tol: float = 1e-6,
        vel_tol: float = 0.02,
    ) -> None:
        self.lo, self.hi, self.vmax, self.dt = lo, hi, vmax, dt
        self.tol, self.vel_tol = tol, vel_tol
        self.violations = 0
        self.non_finite = 0
        self.max_speed_ratio = 0.0
        self._prev: np.ndarray | None = None
        self._digest = hashlib.sha256()

    @classmethod
    def of(cls, description: AlohaDescription, dt: float) -> CommandAudit:
        """Against the description's ranges and velocity limits, at control period dt."""
        return cls(description.lo, description.hi, description.vmax, dt)

    @property
    def digest(self) -> str:
        """A fingerprint of every command sent: equal digests, identical episodes."""
        return self._digest.hexdigest()[:16]

    def on_step(self, rec: StepRecord) -> None:
        q = rec.q_command
        self._digest.update(np.ascontiguousarray(q, dtype=np.float64).tobytes())
        bad = False
        if not np.all(np.isfinite(q)):
            self.non_finite += 1
            bad = True
        elif np.any(q < self.lo - self.tol) or np.any(q > self.hi + self.tol):
            bad = True
        if self._prev is not None and np.all(np.isfinite(q)):
            ratio = float(np.max(np.abs(q - self._prev) / self.dt / self.vmax))
            self.max_speed_ratio = max(self.max_speed_ratio, ratio)
            bad = bad or ratio > 1.0 + self.vel_tol
        self.violations += int(bad)
        self._prev = q.copy()


class EventLog(StepSubscriber):
    """Collects safety events, z_mod statistics and what the reactions really did (holds,
    what the policy was sent while z_mod = 0) for the summary: the drills judge effects,
    not only the events that announce them."""

    def __init__(self) -> None:
        self.events: list[dict[str, Any]] = []
        self.steps = 0
        self.z_mod_on_steps = 0
        self.z_mod_switches = 0
        self.holds: list[dict[str, Any]] = []  # {start, end (None: to the end), end_speed}
        self.depth_requests_while_off = 0  # requests with z_mod = 1 or depth while it was 0
        self.modality_routing_without_depth = 0  # tokens sent to modality experts, z_mod = 0
        self.request_frame_age_s: list[float] = []  # the oldest frame of each request sent
        self._request_z: dict[int, int] = {}
        self._last_z: int | None = None
        self._prev_q: np.ndarray | None = None
        self._prev_t = 0.0

    def on_step(self, rec: StepRecord) -> None:
        self.steps += 1
        self.z_mod_on_steps += int(rec.z_mod == 1)
        if self._last_z is not None and rec.z_mod != self._last_z:
            self.z_mod_switches += 1
        self._last_z = rec.z_mod
        for e in rec.events:
            self.events.append({"t": round(e.t, 4), "kind": e.kind, "detail": e.detail})
        self._requests(rec)
        self._hold(rec)

    def _requests(self, rec: StepRecord) -> None:
        if rec.request_z_mod is not None:
            self._request_z[rec.step] = rec.request_z_mod
            stamps = [rec.obs.cams[c].rgb_stamp for c in (rec.policy_input or {}).get("images", {})
                      if c in rec.obs.cams]
            if stamps:
                self.request_frame_age_s.append(rec.t + rec.clock_origin - min(stamps))
            sent_depth = bool((rec.policy_input or {}).get("depth"))
            if rec.z_mod == 0 and (rec.request_z_mod == 1 or sent_depth):
                self.depth_requests_while_off += 1
        if rec.chunk is not None and self._request_z.get(rec.chunk.obs_step) == 0:
            for layer in rec.chunk.routing:
                experts = np.asarray(layer.get("experts", []))
                self.modality_routing_without_depth += int(np.sum(experts >= layer["n_general"]))

    def _hold(self, rec: StepRecord) -> None:
        q = np.asarray(rec.q_command, dtype=np.float64)
        dt = rec.t - self._prev_t
        speed = (float(np.max(np.abs(q - self._prev_q)[ARM_JOINTS])) / dt
                 if self._prev_q is not None and dt > 0 else 0.0)
        self._prev_q, self._prev_t = q.copy(), rec.t
        open_hold = self.holds[-1] if self.holds and self.holds[-1]["end"] is None else None
        if rec.holding and open_hold is None:
            self.holds.append({"start": round(rec.t, 4), "end": None, "end_speed": 0.0})
        elif rec.holding:
            open_hold["end_speed"] = round(speed, 4)  # the arms' speed, last held step
        elif open_hold is not None:
            open_hold["end"] = round(rec.t, 4)

    def frame_age(self) -> dict[str, float | int]:
        """How old the frames were that the policy was sent (the oldest camera's, robot
        clock): at each request, age = request time - capture stamp."""
        ages = 1000.0 * np.asarray(self.request_frame_age_s or [np.nan])
        def pct(q: float) -> float:
            return round(float(np.percentile(ages, q)), 1) if self.request_frame_age_s else None
        return {"requests": len(self.request_frame_age_s), "ms_p50": pct(50), "ms_p99": pct(99),
                "ms_max": pct(100)}

    @property
    def depth_available_fraction(self) -> float:
        return self.z_mod_on_steps / self.steps if self.steps else 0.0


def summarize(meta: dict[str, Any], seed: int, log: EventLog, audit: CommandAudit, *,
              score: Score | None, end_reason: str, executor: Executor, control_dt: float,
              wall_s: float, loop: dict[str, Any] | None = None,
              variation: dict[str, float | str] | None = None,
              cameras: dict[str, int] | None = None) -> dict[str, Any]:
    """summary.json of one episode: `score` is the last step's (None off the twin)."""
    return {
        "robot": meta.get("robot"),
        "task": meta.get("task"),
        "policy": meta.get("policy"),
        "policy_note": meta.get("policy_note", ""),
        "seed": seed,
        "fabric": meta.get("fabric"),  # the fold's cloth (configs/fabrics.yaml), else None
        "success": bool(score.success) if score else False,
        "score": float(score.score) if score else 0.0,
        "subgoals": dict(score.subgoals) if score else {},
        "measures": dict(score.measures) if score else {},
        "variation": dict(variation or {}),  # the twin task's own draw (objects); {} else
        "scene": meta.get("scene"),  # the twin's scene draw (twin/variation.py); None on hardware
        "steps": log.steps,
        "sim_time_s": round(log.steps * control_dt, 4),
        "wall_time_s": round(wall_s, 3),
        "end_reason": end_reason,
        "depth_available_fraction": round(log.depth_available_fraction, 4),
        "z_mod_switches": log.z_mod_switches,
        "holds": log.holds,
        "depth_requests_while_off": log.depth_requests_while_off,
        "modality_routing_without_depth": log.modality_routing_without_depth,
        "safety_events": log.events,
        "limit_violations": audit.violations,
        "non_finite_commands": audit.non_finite,
        "max_speed_ratio": round(audit.max_speed_ratio, 4),
        "command_digest": audit.digest,
        "recording": meta.get("recording"),
        "executor": {**executor.stats.summary(), "replan": executor.schedule.replan},
        "loop": loop or {"clock": "sim"},  # wall clock: missed deadlines, start jitter
        "frame_age": log.frame_age(),  # of the frames each request sent the policy
        "camera_thread": dict(cameras or {}),  # the twin's, on the wall clock; {} else
        "process": process.sample(),  # at the episode's end: does a long run grow?
    }


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write next to the target and rename: a reader never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(data, f, indent=2, default=_jsonable)
            f.write("\n")
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a summary is for everyone
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")
