"""The executor: chunks in, one safe command per control step out.

    schedule -> blend -> mink limits -> ruckig -> guard -> robot.command()

Simulated time (the default in the twin):

    ex.reset(obs.qpos)
    for step in range(n):
        if ex.wants_chunk(step):
            d_plan, d = latency.planned_steps, latency.sample_steps()
            guide = ex.begin_request(step, d_plan)        # None unless rtc (and warm)
            out = policy.infer(obs_dict, z_mod=z, seed=seed, guide=guide)
            ex.add_chunk(out["actions"], step, step + d)
        res = ex.step(step, obs.qpos)
        robot.command(res.q_command)

With --realtime the request runs on a worker and `add_chunk` is called at the first
step after its answer arrived, with `usable_step` = that step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from robots.aloha.description import CAMERAS
from safety.chunks import chunk_problem
from safety.events import Event
from safety.guard import CommandGuard
from stack.errors import UserError
from stack.executor.blending import Chunk, make_blender
from stack.executor.config import ExecutorConfig
from stack.executor.limits import LimitsFilter
from stack.executor.robot import ARM_JOINTS, SIDES, JointLimits, check_limits
from stack.executor.schedule import ChunkSchedule, LatencyModel
from stack.executor.smoothing import Smoother
from stack.executor.stats import ExecutorStats

JOINT_NAMES = [f"{s} {n}" for s in SIDES for n in (*ARM_JOINTS, "gripper")]
START_TOLERANCE = 0.03  # how far past a range bound a start reading may be (sensor noise)


def warmup_observation(policy, desc: JointLimits) -> dict:
    """A neutral observation for timing a policy: black frames, the home pose."""
    size = policy.image_size or 96
    h, w = (size, size) if isinstance(size, int) else tuple(size)[:2]
    cams = policy.cameras or CAMERAS
    return {
        "images": {c: np.zeros((h, w, 3), np.uint8) for c in cams},
        "depth": {c: np.zeros((h, w), np.float32) for c in cams},
        "state": np.asarray(desc.home, np.float32),
        "prompt": "",
    }


@dataclass
class ExecStep:
    """One control step's stages (DESIGN.md section 6: /robot/joints/*)."""

    q_policy: np.ndarray  # the blended target (joint mode: 14 joints; ee mode: 2 x [pose, gripper])
    q_limited: np.ndarray  # after the mink limits filter
    q_command: np.ndarray  # after ruckig and the guard: what to send
    events: list[Event] = field(default_factory=list)
    chunk_left: int = 0  # steps left in the newest usable chunk (0: holding its last action)
    nearest_m: float = float("nan")  # nearest collision pair within detection range (m)
    holding: bool = False  # safe hold in force


class Executor:
    def __init__(
        self,
        cfg: ExecutorConfig,
        desc: JointLimits,
        model: mujoco.MjModel,
        control_dt: float = 0.02,
        chunk_rows: int | None = None,
    ) -> None:
        """`chunk_rows`: rows of the policy's chunks (its `horizon`), for `replan: auto`."""
        check_limits(desc)
        self.cfg = cfg
        self.dt = control_dt
        self.desc = desc
        self.schedule = ChunkSchedule(cfg.replan_steps(chunk_rows), cfg.min_remaining)
        self.latency = LatencyModel(cfg.latency, control_dt)
        self.blender = make_blender(cfg.strategy, cfg.ensemble_decay, cfg.rtc.schedule)
        self.limits = LimitsFilter(model, desc, cfg.limits, control_dt, cfg.mode)
        self.smoother = Smoother(desc, cfg.smoothing, control_dt)
        g = cfg.guard
        self.guard = CommandGuard(
            desc.lo, desc.hi, desc.vmax, desc.amax, control_dt,
            g.range_tolerance, g.rate_tolerance, g.check_acceleration, JOINT_NAMES,
        )  # fmt: skip
        self._target = np.zeros(14)
        self._limited = np.zeros(14)
        self._command = np.zeros(14)
        self._guide: dict | None = None
        self._pending_events: list[Event] = []
        self._hold_pose = np.zeros(14)
        self.holding = False
        self._collision_was_active = False
        self._ready = False
        self._active_chunk = None
        self.stats = ExecutorStats(control_dt)

    # -- episode ---------------------------------------------------------------------

    def reset(self, q_measured: np.ndarray, seed: int = 0) -> None:
        """Cold start: hold the measured pose (never zeros or a mean) until a chunk is
        usable. `seed` seeds the simulated latency jitter of this episode."""
        q = np.asarray(q_measured, float)
        if q.shape != (14,) or not np.all(np.isfinite(q)):
            raise UserError("executor reset needs the 14 measured joint positions, all finite")
        self.blender.reset()
        self.schedule.reset()
        self._guide = None
        self._pending_events = []
        self.holding = False
        self._collision_was_active = False
        lo, hi = np.asarray(self.desc.lo, float), np.asarray(self.desc.hi, float)
        outside = np.maximum(lo - q, q - hi)
        if np.any(outside > START_TOLERANCE):
            i = int(np.argmax(outside))
            raise UserError(
                f"the robot starts with {JOINT_NAMES[i]} at {q[i]:.4g}, outside its range "
                f"[{lo[i]:.3f}, {hi[i]:.3f}]: move it inside or fix the robot description"
            )
        self._hold_pose = np.clip(q, lo, hi)  # a reading just past a bound: hold the bound
        self._target[:] = self._hold_pose
        self.limits.reset(self._hold_pose)
        self.smoother.reset(self._hold_pose)
        self.guard.reset(self._hold_pose)
        self._command[:] = self._hold_pose
        self._active_chunk = None
        self.stats.reset(self._hold_pose)
        self.latency.reseed(seed)
        self._ready = True

    # -- chunks ----------------------------------------------------------------------

    def wants_chunk(self, step: int) -> bool:
        return self._ready and self.schedule.wants_chunk(step)

    def guide(self, step_obs: int, delay_steps: int) -> dict | None:
        """The RTC guide for a request at `step_obs` whose chunk is usable `delay_steps`
        later; None for the other strategies and at a cold start. The executor keeps it,
        so that the chunk computed with it runs the frozen prefix exactly."""
        if self.cfg.strategy != "rtc":
            return None
        g = self.blender.guide(step_obs, delay_steps, self.cfg.rtc.max_guidance_weight)
        self._guide = None if g is None else {**g, "obs_step": step_obs}
        return g

    def begin_request(self, step_obs: int, delay_steps: int) -> dict | None:
        """Mark a request in flight (until its chunk is usable) and return its guide.
        (A loop that tracks in-flight requests itself may call `guide` alone.)"""
        self.schedule.begin(step_obs, delay_steps)
        return self.guide(step_obs, delay_steps)

    def latency_s(self, policy=None) -> float:
        """The simulated inference delay: configured, or ("auto") the median of warm-up
        calls of `policy` on a neutral observation (black frames, the home pose)."""
        if self.latency.seconds is None:
            if policy is None:
                raise ValueError("latency.seconds is 'auto': pass the policy to time it")
            obs = warmup_observation(policy, self.desc)
            self.latency.calibrate(lambda: policy.infer(obs, z_mod=1, seed=0))
        return float(self.latency.seconds)

    def cancel_request(self) -> None:
        """The policy did not answer (stall, error): forget the request; the next step may ask."""
        self.schedule.cancel()
        self._guide = None

    def add_chunk(self, actions: np.ndarray, obs_step: int, usable_step: int) -> bool:
        """Take a chunk computed from the observation at `obs_step` (actions[0] is for it),
        usable from `usable_step`. A malformed or non-finite chunk is refused (False, and a
        guard_nan event on the next step): the current chunk keeps running."""
        a = np.asarray(actions)
        problem = chunk_problem(a)
        if problem:
            self._refuse(obs_step * self.dt, f"{problem} (from step {obs_step}): refused")
            return False
        if usable_step < obs_step:
            raise ValueError(f"usable_step {usable_step} is before obs_step {obs_step}")
        chunk = Chunk(a.astype(np.float64), obs_step, usable_step)
        if self.cfg.strategy == "rtc":
            g = self._guide if self._guide and self._guide["obs_step"] == obs_step else None
            self.blender.add_guided(chunk, g)
        else:
            self.blender.add(chunk)
        self._guide = None
        self.schedule.arrived(obs_step, usable_step, chunk.last_step)
        return True

    def _refuse(self, t: float, detail: str) -> None:
        self._pending_events.append(Event(t, "guard_nan", detail))
        self.cancel_request()

    # -- safe hold -------------------------------------------------------------------

    def safe_hold(self, reason: str, t: float = float("nan")) -> Event:
        """Brake the arms to rest through ruckig and keep everything there until resume()."""
        self.holding = True
        self.smoother.hold(True)
        return Event(t, "safe_hold", reason)

    def resume(self, t: float = float("nan")) -> Event:
        """Back to the chunks, from where the hold left the robot (chunks from before the
        hold are dropped; until a fresh one is usable the pose is held)."""
        self.holding = False
        q = self.smoother.position.copy()
        self.limits.reset(q)
        self.smoother.reset(q, self.smoother.velocity.copy())
        self.blender.reset()
        self.schedule.reset()
        self._guide = None
        self._hold_pose = q
        return Event(t, "resume", "executor follows the policy again")

    # -- the control step ------------------------------------------------------------

    def step(self, step: int, q_measured: np.ndarray) -> ExecStep:
        if not self._ready:
            raise ValueError("call Executor.reset(q_measured) before the first step")
        t = step * self.dt
        events, self._pending_events = self._pending_events, []
        target = self._target
        from_chunk = self.blender.target(step, target)
        if not from_chunk:  # cold start, or after resume: hold where the robot is
            target[:] = self._hold_pose
        if self.holding:
            self.smoother.step(target, self._command)
            self._limited[:] = self._command
            self.limits.reset(self._command)
        else:
            self.limits.step(target, self._limited, joints=not from_chunk)
            if not self.smoother.step(self._limited, self._command):
                detail = f"ruckig failed ({self.smoother.error}): braked this step"
                events.append(Event(t, "smoothing_fallback", detail))
        active = self.limits.collision_active
        if active and not self._collision_was_active:
            events.append(
                Event(t, "collision_margin", f"nearest pair at {self.limits.nearest:.3f} m")
            )
        self._collision_was_active = active
        verdict = self.guard.check(self._command)
        if not verdict.ok:
            events.append(Event(t, verdict.kind, verdict.detail))
            self._command[:] = self.guard.prev  # hold the last good command
            self.smoother.reset(self._command)
            if self.holding:
                self.smoother.hold(True)
            self.limits.reset(self._command)
        self.guard.accept(self._command)
        newest = self.blender.buffer.newest_active(step)
        left = max(newest.last_step - step, 0) if newest is not None else 0
        seam = newest is not None and newest is not self._active_chunk
        self._active_chunk = newest
        self.stats.update(target, self._command, seam, not verdict.ok)
        return ExecStep(
            target.copy(),
            self._limited.copy(),
            self._command.copy(),
            events,
            left,
            self.limits.nearest,
            self.holding,
        )
