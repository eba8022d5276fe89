"""The loop's clock: one control period per step, and on the wall clock its deadlines.

On simulated time (the twin without `--realtime`) a step ends by stepping the twin; no
wall time is kept. On the wall clock (`--realtime`, the real robot) step k is due at
t0 + k * dt. Its start jitter is how late it began against that; a step that began a
whole period late or more (the one before overran into its period) missed its deadline.
After a miss the schedule starts again from that step: the loop never runs steps back to
back to catch up, which would send commands faster than the executor's limits assume.
"""

from __future__ import annotations

import math
import time

import numpy as np

from robots.aloha.interface import TwinRobot


class LoopClock:
    def __init__(self, dt: float, twin: TwinRobot | None, realtime: bool) -> None:
        self.dt = dt
        self.twin = twin
        self.wall = realtime or twin is None  # the real robot always keeps the wall clock
        self.missed = 0
        self.lateness_s: list[float] = []  # every step's start jitter (wall clock only)
        self._due = math.nan  # when the present step was due

    def start(self) -> float | None:
        """Mark the start of a step; its lateness (s) on the wall clock, else None."""
        if not self.wall:
            return None
        now = time.monotonic()
        if math.isnan(self._due):
            self._due = now
        late = max(0.0, now - self._due)
        if late >= self.dt:
            self.missed += 1
            self._due = now  # start the schedule again from here: no burst of steps
        self.lateness_s.append(late)
        return late

    def end(self) -> None:
        """End the step: step the twin, and on the wall clock wait for the next period."""
        if self.twin is not None:
            self.twin.advance(self.dt)
        if self.wall:
            self._due += self.dt
            left = self._due - time.monotonic()
            if left > 0:
                time.sleep(left)

    def summary(self) -> dict[str, object]:
        """summary.json's `loop`: which clock, and on the wall clock how it kept time."""
        if not self.wall:
            return {"clock": "sim"}
        late_ms = 1000.0 * np.asarray(self.lateness_s or [0.0])
        return {
            "clock": "wall",
            "period_ms": round(1000.0 * self.dt, 3),
            "steps": len(self.lateness_s),
            "missed_deadlines": self.missed,
            "jitter_ms_p50": round(float(np.percentile(late_ms, 50)), 3),
            "jitter_ms_p99": round(float(np.percentile(late_ms, 99)), 3),
            "jitter_ms_max": round(float(late_ms.max()), 3),
        }
