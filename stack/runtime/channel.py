"""Asking the policy for chunks while the robot keeps moving.

Two clocks (DESIGN.md section 3). On simulated time the policy is called at once and
its chunk is held back until `obs_step + delay_steps`, so an evaluation is
deterministic for a seed and runs as fast as the CPU allows. On the wall clock the
policy runs on its own thread and the chunk is usable when it arrives.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from stack.runtime.step import ChunkEvent


@dataclass
class Request:
    obs_step: int
    policy_input: dict
    z_mod: int
    seed: int
    guide: dict | None


def _chunk(out: dict, req: Request, usable_step: int, latency_s: float) -> ChunkEvent:
    actions = np.asarray(out["actions"], dtype=np.float32)
    return ChunkEvent(
        actions=actions,
        obs_step=req.obs_step,
        usable_step=usable_step,
        latency_s=latency_s,
        routing=list(out.get("routing") or []),
    )


class SimulatedInference:
    """Synchronous inference with a simulated latency of `delay_s` (plus injected stalls)."""

    def __init__(self, policy: Any, control_dt: float, delay_s: float) -> None:
        self.policy = policy
        self.dt = control_dt
        self.delay_s = delay_s
        self._pending: ChunkEvent | None = None
        self.in_flight_since: int | None = None

    @property
    def in_flight(self) -> bool:
        return self._pending is not None

    def delay_steps(self) -> int:
        return math.ceil(self.delay_s / self.dt - 1e-9)

    def submit(self, req: Request) -> None:
        out = self.policy.infer(req.policy_input, z_mod=req.z_mod, seed=req.seed, guide=req.guide)
        # A stalled or slow policy (a fault, or a remote server) reports its extra time.
        extra = float((out.get("timing") or {}).get("simulated_extra_s", 0.0))
        latency = self.delay_s + extra
        usable = req.obs_step + math.ceil(latency / self.dt - 1e-9)
        self._pending = _chunk(out, req, usable, latency)
        self.in_flight_since = req.obs_step

    def poll(self, step: int) -> ChunkEvent | None:
        if self._pending is not None and step >= self._pending.usable_step:
            chunk, self._pending, self.in_flight_since = self._pending, None, None
            return chunk
        return None

    def close(self) -> None:
        pass


class ThreadedInference:
    """Inference on its own thread (`--realtime`, the real robot): latency is real."""

    def __init__(self, policy: Any, control_dt: float, step_clock: Any) -> None:
        self.policy = policy
        self.dt = control_dt
        self.step_clock = step_clock  # () -> the current control step
        self._lock = threading.Lock()
        self._done: ChunkEvent | None = None
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self.in_flight_since: int | None = None
        self._measured: list[float] = []

    @property
    def in_flight(self) -> bool:
        return self._thread is not None

    def delay_steps(self) -> int:
        """Expected delay, from the median of measured latencies (no running max: one
        cold-start spike must not inflate every later estimate, DESIGN.md section 14)."""
        if not self._measured:
            return 0
        return math.ceil(float(np.median(self._measured[-20:])) / self.dt - 1e-9)

    def submit(self, req: Request) -> None:
        t0 = time.monotonic()
        self.in_flight_since = req.obs_step

        def work() -> None:
            try:
                out = self.policy.infer(
                    req.policy_input, z_mod=req.z_mod, seed=req.seed, guide=req.guide
                )
                latency = time.monotonic() - t0
                chunk = _chunk(out, req, self.step_clock(), latency)
                with self._lock:
                    self._done = chunk
                    self._measured.append(latency)
            except BaseException as e:  # surfaced on the loop thread by poll()
                with self._lock:
                    self._error = e

        self._thread = threading.Thread(target=work, name="policy-inference", daemon=True)
        self._thread.start()

    def poll(self, step: int) -> ChunkEvent | None:
        with self._lock:
            chunk, self._done = self._done, None
            error, self._error = self._error, None
        if error is not None:
            self._thread, self.in_flight_since = None, None
            raise error
        if chunk is not None:
            chunk.usable_step = step
            self._thread, self.in_flight_since = None, None
        return chunk

    def close(self) -> None:
        if self._thread is not None:
            self._thread.join(timeout=5.0)
