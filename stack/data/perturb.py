"""Perturbed demonstrations (DART, Laskey et al. 2017): the expert's commands reach the
arms with a smooth random offset, while the dataset records the expert's clean targets.

A policy cloned from clean demonstrations only ever saw the expert's own path; closed
loop, it drifts a little off it and has never been shown the way back. Here the arms are
pushed off the path (the cameras and the joint readings see the drifted arm) and the label
stays the expert's target for that moment, which is the correction. The scripted expert
plans once from the initial scene and is a function of time, so its target does not
follow the drift: exactly the label DART wants.

The offset is added at the robot's command boundary, after the executor's limits, so it
is a twin-only tool for making data, never part of a deployed stack. It is C1-smooth
(random values every `period_s`, joined by smoothsteps), ramps in from zero over the
first period, leaves the grippers alone, and is clipped to the joint ranges.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robots.aloha.description import ARM_INDEX


class SmoothOffset:
    """A seeded, C1-smooth random offset per arm joint (rad), a function of time only."""

    def __init__(self, std: float, seed: int, period_s: float = 1.0, horizon_s: float = 600.0):
        if std < 0 or period_s <= 0:
            raise ValueError("perturbation: give std >= 0 (rad) and period_s > 0 (s)")
        self.std, self.period_s = float(std), float(period_s)
        n = int(np.ceil(horizon_s / period_s)) + 2
        rng = np.random.default_rng([seed, 0xDA27])
        self._knots = rng.normal(0.0, std, size=(n, len(ARM_INDEX)))
        self._knots[0] = 0.0  # the episode starts where the expert starts

    def __call__(self, t: float) -> np.ndarray:
        """[14] offset at time t (s): zero on the grippers."""
        out = np.zeros(14)
        if self.std == 0:
            return out
        u = max(0.0, t) / self.period_s
        j = min(int(u), len(self._knots) - 2)
        s = min(u - j, 1.0)
        s = s * s * (3.0 - 2.0 * s)  # smoothstep: no velocity jump at a knot
        out[list(ARM_INDEX)] = self._knots[j] + (self._knots[j + 1] - self._knots[j]) * s
        return out


class PerturbedRobot:
    """A robot whose arm commands get `offset(robot time)` added (clipped to the ranges)."""

    def __init__(self, robot: Any, offset: SmoothOffset):
        self._robot = robot
        self.offset = offset

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    def command(self, q: np.ndarray) -> None:
        q = np.asarray(q, dtype=np.float64) + self.offset(self._robot.now())
        self._robot.command(self._robot.description.clip(q))
