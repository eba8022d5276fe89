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
        self.lo, self.hi = np.asarray(desc.lo, float), np.asarray(desc.hi, float)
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
        """Write the next command into `out`. Should ruckig fail to synchronize the joints
        (a numerical corner, e.g. a joint exactly at its velocity bound), the step is
        planned per joint instead; failing that the arms brake this step (False, the reason
        in `error`), and if even that fails `out` holds the last position (False)."""
        if not self.holding:
            self.inp.target_position = target
        if self._update():
            self._advance(out)
            return True
        self.inp.synchronization = ruckig.Synchronization.No
        ok = self._update()
        self.inp.synchronization = ruckig.Synchronization.Time
        braked = False
        if not ok:  # brake: the velocity interface toward rest always has a solution
            self.inp.control_interface = ruckig.ControlInterface.Velocity
            ok = braked = self._update()
            self.hold(self.holding)
        if not ok:
            out[:] = self.inp.current_position
            return False
        self._advance(out)
        return not braked

    def _advance(self, out: np.ndarray) -> None:
        """Take ruckig's step, stopped at the joint ranges. Community ruckig has no
        position limits: a joint that arrives at a target on its bound still moving
        (a gripper opened fully, quickly) overshoots it by a hair, which the guard would
        refuse and hold the whole command for. Such a joint stops on its bound instead."""
        out[:] = self.out.new_position
        self.out.pass_to_input(self.inp)
        past = (out < self.lo) | (out > self.hi)
        if past.any():
            np.clip(out, self.lo, self.hi, out=out)
            v, a = np.array(self.inp.current_velocity), np.array(self.inp.current_acceleration)
            v[past] = 0.0
            a[past] = 0.0
            self.inp.current_position = out.copy()
            self.inp.current_velocity, self.inp.current_acceleration = v, a

    def _update(self) -> bool:
        try:
            result = self.otg.update(self.inp, self.out)
        except ruckig.RuckigError as e:
            self.error = next((ln for ln in str(e).splitlines() if ln.strip()), "ruckig error")
            return False
        if result in (ruckig.Result.Working, ruckig.Result.Finished):
            return True
        self.error = result.name
        return False

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.inp.current_position)

    @property
    def velocity(self) -> np.ndarray:
        return np.asarray(self.inp.current_velocity)
