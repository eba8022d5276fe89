"""What moves the emulated followers' joints: a Physics takes the servos' goals and steps.

Units: the real robot's (description `grippers.real`: arm joints and the gripper motor in
rad), 14 joints in the joint-vector order. A joint whose servos do not drive it (torque
off, a watchdog stop) has the target NaN: it stays where it is.

`ServoPhysics` is a servo's own response (a rate-limited approach to the goal): fast, for
tests and benches. `TwinPhysics` is the MuJoCo twin through its backend: the arms and the
task's objects (cloth, vegetables) move as in `stack run --robot aloha_twin`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from robots.aloha.description import GRIPPER_INDEX, AlohaDescription, load_description

REAL = "real"  # the description's gripper mapping of the real robot


class Physics(Protocol):
    dt: float  # the step it takes, s

    def positions(self) -> np.ndarray:
        """float64[14], real units."""

    def velocities(self) -> np.ndarray: ...

    def step(self, targets: np.ndarray) -> None:
        """Drive toward targets (float64[14], NaN = not driven) for dt seconds."""


class ServoPhysics:
    """Each joint goes to its goal at the servo's no-load speed at most."""

    def __init__(self, description: AlohaDescription | None = None, dt: float = 0.005,
                 speed: float = 4.0):
        self.description = d = description or load_description()
        self.dt, self.speed = dt, speed
        self.q = d.to_native(d.home, REAL)
        self.qd = np.zeros(14)

    def positions(self) -> np.ndarray:
        return self.q.copy()

    def velocities(self) -> np.ndarray:
        return self.qd.copy()

    def step(self, targets: np.ndarray) -> None:
        goal = np.where(np.isnan(targets), self.q, targets)
        move = np.clip(goal - self.q, -self.speed * self.dt, self.speed * self.dt)
        self.q = self.q + move
        self.qd = move / self.dt


class TwinPhysics:
    """The twin (robots.aloha.twin_backend) as the followers' world, on its own clock. The
    task's scorer runs every `score_every` steps (it costs more than the fold's physics;
    the emulator reports the score at the end, a control-rate score buys nothing)."""

    def __init__(self, twin, dt: float = 0.02, score_every: int = 5):
        self.twin, self.dt = twin, dt  # a connected TwinBackend
        self.description = twin.description
        self.score_every = max(1, int(score_every))
        self._steps = 0
        # What an undriven joint holds: its last goal, at first the pose the twin starts in.
        # Re-targeting it to where it is each step would let gravity pull it down step by
        # step (the arms sagged 0.2-0.4 rad in the seconds before a stack connected, and
        # every episode then started off the twin's home pose).
        self._held = self.positions()

    def positions(self) -> np.ndarray:
        q, _ = self.twin.joints()
        return self.description.to_native(q, REAL)

    def velocities(self) -> np.ndarray:
        _, qd = self.twin.joints()
        gi = list(GRIPPER_INDEX)
        qd[gi] *= self.description.gripper(REAL).span
        return qd

    def step(self, targets: np.ndarray) -> None:
        d = self.description
        driven = ~np.isnan(targets)
        self._held[driven] = targets[driven]
        goal = d.from_native(self._held, REAL)
        self.twin.command(np.clip(goal, d.lo, d.hi))
        self._steps += 1
        self.twin.advance(self.dt, score=self._steps % self.score_every == 0)
