"""Joint readings a motor could not have produced: NaN/Inf, far out of range, jumps.

A jump is judged against the last plausible reading and the time since it: a joint
that moved farther than `jump_factor x v_max x dt + jump_slack` did not really move
(an encoder glitch, a corrupted packet). Judging against the last *plausible* reading
means a one-reading spike is flagged once, and the reading after it is normal again.
"""

from __future__ import annotations

import math

import numpy as np

from safety.config import JointsConfig
from safety.health import OK, HealthState, failed


class JointMonitor:
    def __init__(
        self, cfg: JointsConfig, lower: np.ndarray, upper: np.ndarray, v_max: np.ndarray,
        names: list[str] | None = None,
    ) -> None:
        self.cfg = cfg
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.asarray(upper, dtype=np.float64)
        self.v_max = np.asarray(v_max, dtype=np.float64)
        n = self.lower.shape[0]
        if self.upper.shape != (n,) or self.v_max.shape != (n,) or np.any(self.lower >= self.upper):
            raise ValueError("joint limits must be matching vectors with lower < upper")
        if np.any(~np.isfinite(self.v_max)) or np.any(self.v_max <= 0):
            raise ValueError("joint velocity limits must be finite and > 0")
        self.names = names or [f"joint {i}" for i in range(n)]
        self._lo = self.lower - cfg.range_margin
        self._hi = self.upper + cfg.range_margin
        self._jump = cfg.jump_factor * self.v_max
        self._q: np.ndarray | None = None  # last plausible reading
        self._stamp = math.nan

    def update(self, stamp: float, qpos: np.ndarray, qvel: np.ndarray | None = None) -> HealthState:
        # The healthy path is a handful of vector operations; reasons are built on failure.
        q = np.asarray(qpos, dtype=np.float64)
        if q.shape != self.lower.shape:
            return failed("implausible", f"joint reading of shape {q.shape}, "
                          f"expected {self.lower.shape}")
        if not np.isfinite(q).all():
            return failed("implausible", f"non-finite position of {self._which(~np.isfinite(q))}")
        v = None if qvel is None else np.asarray(qvel, dtype=np.float64)
        if v is not None and not np.isfinite(v).all():
            return failed("implausible", f"non-finite velocity of {self._which(~np.isfinite(v))}")
        out = (q < self._lo) | (q > self._hi)
        if out.any():
            i = int(np.argmax(out))
            return failed("implausible", f"{self.names[i]} at {q[i]:.3f}, outside its range "
                          f"[{self.lower[i]:.3f}, {self.upper[i]:.3f}] by more than "
                          f"{self.cfg.range_margin:g}")
        if v is not None:
            ratio = np.abs(v) / self.v_max
            if ratio.max() > self.cfg.velocity_factor:
                i = int(np.argmax(ratio))
                return failed("implausible", f"{self.names[i]} velocity {v[i]:.3f}, "
                              f"{ratio[i]:.1f}x its limit")
        state = OK
        if self._q is not None and stamp > self._stamp:
            dt = stamp - self._stamp
            step = np.abs(q - self._q)
            ratio = step / (self._jump * dt + self.cfg.jump_slack)
            i = int(np.argmax(ratio))
            if ratio[i] > 0.5:
                r = float(ratio[i])
                why = (f"{self.names[i]} moved {step[i]:.3f} in {dt:.3f} s: {r:.2f} of the most "
                       f"its motor can ({self.cfg.jump_factor:g} x v_max x dt + "
                       f"{self.cfg.jump_slack:g})")
                if r >= 1.0:
                    return failed("implausible", why)  # not accepted as the new reference
                state = HealthState("degraded", 2.0 * (1.0 - r), why, "implausible")
        if self._q is None or stamp > self._stamp:
            self._q, self._stamp = q.copy(), stamp
        return state

    def _which(self, mask: np.ndarray) -> str:
        return ", ".join(self.names[i] for i in np.flatnonzero(mask)[:3])
