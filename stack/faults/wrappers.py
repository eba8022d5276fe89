"""Policy and link faults: wrappers with the policy's and the robot's face.

FaultyPolicy: within its window a policy stalls (one request, once), slows (every
request) or returns NaN actions. On simulated time the extra latency is reported in
the result's `timing["simulated_extra_s"]`, which the loop's latency simulation adds
(stack/runtime/channel.py); on the wall clock the call really takes that much longer.

FaultyRobot: within a `link:drop` window nothing gets through: reads return the last
observation (its stamps stop), `link()` reports the link down with a growing reply age,
and commands and holds are lost, so the servos keep their last goal, as real ones do.
`joints:J:spike` corrupts the position reading of joint J (once, or on every read in
its window). Everything else (advance, score, ...) is the wrapped robot's.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from robots.aloha.description import JOINT_NAMES
from robots.aloha.interface import LinkHealth, Observation, TwinRobot
from stack.faults.grammar import Fault


class FaultyPolicy:
    def __init__(self, policy: Any, faults: Sequence[Fault], clock: Callable[[], float],
                 realtime: bool = False) -> None:
        self._policy = policy
        self._faults = list(faults)
        self._clock = clock
        self._realtime = realtime
        self._spent: set[int] = set()  # one-shot faults already used

    def __getattr__(self, name: str) -> Any:
        return getattr(self._policy, name)

    # The face, the wrapped policy's (PolicyFace): written out, so the type says it.
    name = property(lambda self: self._policy.name)
    horizon = property(lambda self: self._policy.horizon)
    action_dim = property(lambda self: self._policy.action_dim)
    state_dim = property(lambda self: self._policy.state_dim)
    cameras = property(lambda self: self._policy.cameras)
    image_size = property(lambda self: self._policy.image_size)
    uses_depth = property(lambda self: self._policy.uses_depth)
    supports_guidance = property(lambda self: self._policy.supports_guidance)
    num_action_tokens = property(lambda self: self._policy.num_action_tokens)
    capacity_ratio = property(lambda self: self._policy.capacity_ratio)

    def infer(self, obs: dict, z_mod: int = 1, seed: int = 0, **kw: Any) -> dict:
        t = self._clock()
        out = dict(self._policy.infer(obs, z_mod=z_mod, seed=seed, **kw))
        extra, nan = 0.0, False
        for i, f in enumerate(self._faults):
            if not f.active(t) or i in self._spent:
                continue
            if f.one_shot:
                self._spent.add(i)
            if f.kind in ("stall", "slow"):
                extra += float(f.value)
            elif f.kind == "nan":
                nan = True
        if nan:
            out["actions"] = np.full_like(np.asarray(out["actions"], dtype=np.float32), np.nan)
        if extra > 0:
            if self._realtime:
                time.sleep(extra)
            else:
                timing = dict(out.get("timing") or {})
                timing["simulated_extra_s"] = float(timing.get("simulated_extra_s", 0.0)) + extra
                out["timing"] = timing
        return out


class FaultyRobot:
    def __init__(self, robot: Any, faults: Sequence[Fault], camera_injectors: Sequence[Any] = ()):
        self._robot = robot
        self._link = [f for f in faults if f.domain == "link"]
        self._spikes = [f for f in faults if f.domain == "joints"]
        self._cams = list(camera_injectors)
        self._spent: set[int] = set()
        self._last_obs: Observation | None = None
        self._last_reply = None  # robot time of the last reading that got through
        self.dropped_commands = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    @property
    def twin(self) -> TwinRobot | None:  # the wrapped robot's: faults do not stop the clock
        return self._robot.twin

    def _down(self) -> bool:
        t = self._robot.now()
        return any(f.active(t) for f in self._link)

    def connect(self) -> None:
        self._robot.connect()

    def close(self) -> None:
        self._robot.close()

    def now(self) -> float:
        return self._robot.now()

    def read(self) -> Observation:
        if self._down() and self._last_obs is not None:
            return copy.copy(self._last_obs)
        obs = self._robot.read()
        t = self._robot.now()
        self._last_reply = t
        if self._cams:
            obs = self._corrupt_cameras(obs, t)
        if self._spikes:
            obs = self._spike(obs, t)
        self._last_obs = obs
        return obs

    def command(self, q: np.ndarray) -> None:
        if self._down():
            self.dropped_commands += 1
            return
        self._robot.command(q)

    def hold(self) -> None:
        if not self._down():
            self._robot.hold()

    def link(self) -> LinkHealth:
        if self._down():
            age = self._robot.now() - (self._last_reply if self._last_reply is not None
                                       else self._robot.now())
            return LinkHealth(False, age, f"no reply from the robot for {age:.2f} s")
        return self._robot.link()

    def _spike(self, obs: Observation, t: float) -> Observation:
        qpos = None
        for i, f in enumerate(self._spikes):
            if not f.active(t) or i in self._spent:
                continue
            if f.one_shot:
                self._spent.add(i)
            if qpos is None:
                qpos = np.array(obs.qpos, dtype=np.float64, copy=True)
            idx = slice(None) if f.target == "*" else JOINT_NAMES.index(f.target)
            qpos[idx] += float(f.value)
        if qpos is None:
            return obs
        out = copy.copy(obs)
        out.qpos = qpos
        return out

    def _corrupt_cameras(self, obs: Observation, t: float) -> Observation:
        cams = {}
        for cam, fr in obs.cams.items():
            fr = copy.copy(fr)
            for inj in self._cams:
                fr.rgb, fr.rgb_stamp = inj.apply(cam, "rgb", fr.rgb, fr.rgb_stamp, t)
                fr.depth, fr.depth_stamp = inj.apply(cam, "depth", fr.depth, fr.depth_stamp, t)
            cams[cam] = fr
        out = copy.copy(obs)
        out.cams = cams
        return out
