"""ruckig at the control rate: a jerk-limited motion toward the limited target.

Every step is one online `update()` from the state ruckig itself produced last
step toward the limited target, at rest: a target at rest is never overshot, so the
command stays inside the ranges and the collision margin the limits filter kept
(community ruckig does not enforce position limits itself). No intermediate
waypoints (DESIGN.md section 13). A safe hold switches to the velocity interface
with a zero target: the arms brake as fast as the limits allow, and stay.
"""

from __future__ import annotations

import numpy as np
import ruckig

from stack.executor.config import SmoothingConfig
from stack.executor.robot import JointLimits


class Smoother:
    def __init__(self, desc: JointLimits, cfg: SmoothingConfig, control_dt: float) -> None:
        self.n = 14
        self.otg = ruckig.Ruckig(self.n, control_dt)
        self.inp = ruckig.InputParameter(self.n)
        self.out = ruckig.OutputParameter(self.n)
        self.inp.max_velocity = np.asarray(desc.vmax, float) * cfg.velocity_scale
        self.inp.max_acceleration = np.asarray(desc.amax, float) * cfg.acceleration_scale
        self.inp.max_jerk = np.asarray(desc.jmax, float) * cfg.jerk_scale
        self.inp.target_velocity = np.zeros(self.n)
        self.inp.target_acceleration = np.zeros(self.n)
        self.holding = False
        self.error = ""  # the last ruckig error, if a step failed

    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Start from `q` (at rest unless `v` is given), in position control."""
        self.inp.current_position = q
        self.inp.current_velocity = np.zeros(self.n) if v is None else v
        self.inp.current_acceleration = np.zeros(self.n)
        self.hold(False)

    def hold(self, on: bool = True) -> None:
        self.holding = on
        self.inp.control_interface = (
            ruckig.ControlInterface.Velocity if on else ruckig.ControlInterface.Position
        )
        self.inp.target_velocity = np.zeros(self.n)

    def step(self, target: np.ndarray, out: np.ndarray) -> bool:
        """Write the next command into `out`; False (out = last position) when ruckig fails."""
        if not self.holding:
            self.inp.target_position = target
        result = self.otg.update(self.inp, self.out)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            self.error = result.name
            out[:] = self.inp.current_position
            return False
        out[:] = self.out.new_position
        self.out.pass_to_input(self.inp)
        return True

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.inp.current_position)

    @property
    def velocity(self) -> np.ndarray:
        return np.asarray(self.inp.current_velocity)
