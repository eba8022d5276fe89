"""The command guard: the last word before `robot.command()`.

Pure numpy. A command passes when it is finite, inside the joint ranges and under
the velocity (and acceleration) bounds with respect to the commands before it;
otherwise the caller holds the last good command and reports the verdict.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class CommandVerdict:
    ok: bool
    kind: str = ""  # guard_nan | guard_clamp (a range or rate bound), DESIGN.md section 10
    detail: str = ""


OK = CommandVerdict(True)


class CommandGuard:
    def __init__(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        vmax: np.ndarray,
        amax: np.ndarray,
        dt: float,
        range_tolerance: float = 1e-6,
        rate_tolerance: float = 0.02,
        check_acceleration: bool = True,
        names: list[str] | None = None,
    ) -> None:
        self.lo = np.asarray(lo, float) - range_tolerance
        self.hi = np.asarray(hi, float) + range_tolerance
        self.max_step = np.asarray(vmax, float) * dt * (1 + rate_tolerance)
        self.max_dstep = np.asarray(amax, float) * dt * dt * (1 + rate_tolerance)
        self.check_acceleration = check_acceleration
        self.dt = dt
        self._mid, self._half = (self.hi + self.lo) / 2, (self.hi - self.lo) / 2
        self._prev_step = np.zeros_like(self.lo)
        self.names = names or [f"joint {i}" for i in range(len(self.lo))]
        self.prev: np.ndarray | None = None
        self.prev2: np.ndarray | None = None

    def reset(self, q: np.ndarray) -> None:
        """Start from the measured pose, at rest."""
        self.prev = np.array(q, float)
        self.prev2 = self.prev.copy()
        self._prev_step[:] = 0.0

    def check(self, q: np.ndarray) -> CommandVerdict:
        """One fused test on the hot path (NaN fails every comparison); the slow path
        below only runs to name what failed."""
        if q.shape == self.lo.shape and self.prev is not None:
            step = q - self.prev
            fine = np.abs(q - self._mid) <= self._half
            fine &= np.abs(step) <= self.max_step
            if self.check_acceleration:
                fine &= np.abs(step - self._prev_step) <= self.max_dstep
            if fine.all():
                return OK
        return self._diagnose(q)

    def _diagnose(self, q: np.ndarray) -> CommandVerdict:
        if q.shape != self.lo.shape:
            return CommandVerdict(False, "guard_nan",
                                  f"command has shape {q.shape}, not {self.lo.shape}")
        if not np.all(np.isfinite(q)):
            i = int(np.argmin(np.isfinite(q)))
            return CommandVerdict(False, "guard_nan", f"{self.names[i]} command is {q[i]}: held")
        bad = (q < self.lo) | (q > self.hi)
        if bad.any():
            i = int(np.argmax(bad))
            rng = f"[{self.lo[i]:.4f}, {self.hi[i]:.4f}]"
            return self._clamp(i, f"command {q[i]:.4f} outside {rng}")
        if self.prev is None:
            return OK
        step = q - self.prev
        over = np.abs(step) > self.max_step
        if over.any():
            i = int(np.argmax(over))
            return self._clamp(i, f"moves {step[i]:.4f} in one step, over {self.max_step[i]:.4f}")
        if self.check_acceleration:
            dstep = step - (self.prev - self.prev2)
            over = np.abs(dstep) > self.max_dstep
            if over.any():
                i = int(np.argmax(over))
                return self._clamp(i, f"accelerates {dstep[i] / self.dt**2:.1f}/s², over its bound")
        return OK

    def _clamp(self, i: int, what: str) -> CommandVerdict:
        return CommandVerdict(False, "guard_clamp", f"{self.names[i]} {what}: held")

    def accept(self, q: np.ndarray) -> None:
        """Record `q` as sent (a passed command, or the held one)."""
        if self.prev is None:
            self.reset(q)
            return
        self.prev2, self.prev = self.prev, np.array(q, float)
        np.subtract(self.prev, self.prev2, out=self._prev_step)
