"""When to ask for a chunk, and when its answer may be used.

On simulated time the delay is a number of control steps fixed for the episode
(configured, or measured once from warm-up calls), plus an optional seeded jitter,
so an episode is deterministic for a seed. With --realtime the loop measures the
real latency and `steps_for(elapsed)` converts it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from stack.errors import UserError
from stack.executor.config import LatencyConfig


class LatencyModel:
    def __init__(self, cfg: LatencyConfig, control_dt: float, seed: int = 0) -> None:
        if not (control_dt > 0):
            raise UserError(f"control_dt must be positive, got {control_dt}")
        self.cfg = cfg
        self.dt = control_dt
        self.seconds: float | None = None if cfg.seconds == "auto" else float(cfg.seconds)
        self._rng = np.random.default_rng(seed)

    def reseed(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def calibrate(self, infer: Callable[[], object]) -> float:
        """Time `infer` (one policy call) warm-up times; keep the median as the delay.

        The first call is timed but discarded: a cold-start spike (allocation,
        compilation) must not set the delay for the whole episode.
        """
        times = []
        for _ in range(self.cfg.warmup_calls + 1):
            t0 = time.perf_counter()
            infer()
            times.append(time.perf_counter() - t0)
        self.seconds = float(np.median(times[1:]))
        return self.seconds

    def steps_for(self, seconds: float) -> int:
        """A latency in seconds as control steps: the first step at or after it."""
        if not math.isfinite(seconds) or seconds < 0:
            raise ValueError(f"latency must be a finite number of seconds >= 0, got {seconds}")
        return int(math.ceil(seconds / self.dt - 1e-9))

    @property
    def planned_steps(self) -> int:
        """The delay the executor plans for (RTC freezes this many steps)."""
        if self.seconds is None:
            raise ValueError(
                "latency.seconds is 'auto' but the policy was not timed: call calibrate() first"
            )
        return self.steps_for(self.seconds)

    def sample_steps(self) -> int:
        """The delay of the next simulated request: planned, plus seeded jitter."""
        extra = self._rng.uniform(0.0, self.cfg.jitter_s) if self.cfg.jitter_s > 0 else 0.0
        return (
            self.steps_for(self.seconds + extra) if self.seconds is not None else self.planned_steps
        )


class ChunkSchedule:
    """Ask every `replan` steps, or when the newest chunk is about to run out; one
    request in flight at a time (a request is in flight until its chunk is usable)."""

    def __init__(self, replan: int, min_remaining: int) -> None:
        self.replan = replan
        self.min_remaining = min_remaining
        self.reset()

    def reset(self) -> None:
        self.last_request: int | None = None
        self.in_flight: int | None = None  # obs step of the request in flight
        self.usable_at: int | None = None  # when its chunk becomes usable (once added)
        self.patience = self.replan  # steps to wait for an answer before asking again
        self.newest_last_step: int | None = None

    def wants_chunk(self, step: int) -> bool:
        if self.in_flight is not None:
            if self.usable_at is not None and step < self.usable_at:
                return False  # answered, not usable yet
            if self.usable_at is None and step < self.in_flight + self.patience:
                return False  # not answered yet
            # an answer that never came within delay + replan steps (dropped upstream,
            # e.g. a chunk a safety check refused): ask again
        if self.last_request is None or self.newest_last_step is None:
            return True
        if step - self.last_request >= self.replan:
            return True
        return self.newest_last_step - step + 1 < self.min_remaining

    def begin(self, step: int, delay_steps: int = 0) -> None:
        self.last_request = step
        self.in_flight = step
        self.usable_at = None
        self.patience = max(delay_steps, 0) + self.replan

    def arrived(self, obs_step: int, usable_step: int, last_step: int) -> None:
        """A chunk was added (whether or not `begin` was called for it)."""
        if self.last_request is None or obs_step > self.last_request:
            self.last_request = obs_step
        if self.in_flight is None or self.in_flight == obs_step:
            self.in_flight = obs_step
            self.usable_at = usable_step
        self.newest_last_step = last_step

    def cancel(self) -> None:
        """The request failed (stalled or rejected): the next step may ask again."""
        self.in_flight = None
        self.usable_at = None
