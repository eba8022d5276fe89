"""Real-time chunking (Black, Galliker, Levine 2025) on the executor's side.

While the next chunk is being computed, the robot keeps running the current one:
the first `d` actions of the new chunk (d = the inference delay in steps) are
therefore already decided, and the policy is asked to *inpaint* the rest so that it
agrees with what is left of the current chunk. The executor builds that guide: the
actions that will run at each of the new chunk's steps, and a weight per step
(1 on the frozen prefix, a soft decay over the rest of the overlap, 0 beyond). The
policy applies it in its sampler with the weight capped at `max_guidance_weight`.

Execution then follows the newest usable chunk, as in open loop, except that the
frozen prefix is taken from the guide exactly, whatever the sampler returned there.
"""

from __future__ import annotations

import numpy as np

from stack.executor.blending.buffer import Chunk
from stack.executor.blending.open_loop import OpenLoop


def prefix_weights(length: int, delay: int, overlap: int, schedule: str = "exp") -> np.ndarray:
    """Per-step guidance weights for a new chunk of `length` steps.

    Steps before `delay` run from the old chunk while inference runs: weight 1.
    Steps in [delay, overlap) are still covered by the old chunk: a soft decay
    (the paper's c_i (e^{c_i} - 1) / (e - 1) with c_i = (overlap - i) / (overlap -
    delay + 1), or linear c_i, or 0 for `hard`). Steps from `overlap` on: 0.
    """
    w = np.zeros(length, dtype=np.float32)
    d = min(max(delay, 0), length)
    w[:d] = 1.0
    end = min(max(overlap, d), length)
    if end > d and schedule != "hard":
        i = np.arange(d, end)
        c = (end - i) / (end - d + 1)
        w[d:end] = c * np.expm1(c) / np.expm1(1.0) if schedule == "exp" else c
    return w


class RealTimeChunking(OpenLoop):
    name = "rtc"

    def __init__(self, schedule: str = "exp") -> None:
        super().__init__()
        if schedule not in ("exp", "linear", "hard"):
            raise ValueError(f"unknown RTC schedule {schedule!r}: use exp, linear or hard")
        self.schedule = schedule

    def guide(self, step_obs: int, delay_steps: int, max_weight: float) -> dict | None:
        """The guide for a chunk requested at `step_obs`, usable `delay_steps` later."""
        newest = self.buffer.newest()
        if newest is None:  # cold start: nothing to agree with
            return None
        length = len(newest.actions)
        actions = np.empty((length, newest.actions.shape[1]), dtype=np.float32)
        for k in range(length):
            actions[k] = self.planned(step_obs + k)  # past the end: the held last action
        overlap = max(newest.last_step - step_obs + 1, 0)
        weights = prefix_weights(length, delay_steps, overlap, self.schedule)
        return {
            "actions": actions,
            "weights": weights,
            "max_weight": float(max_weight),
            "frozen": int(min(max(delay_steps, 0), length)),
        }

    def add_guided(self, chunk: Chunk, guide: dict | None) -> None:
        """Add a chunk computed with `guide`: its frozen prefix is the guide's, exactly."""
        if guide is not None and len(guide["actions"]) == len(chunk.actions):
            n = guide["frozen"]
            chunk.actions[:n] = guide["actions"][:n]
        self.add(chunk)
