"""Temporal ensembling (ACT, Zhao et al. 2023): average every chunk that covers a step.

Weights w_i = exp(-m i) with i = 0 for the oldest covering chunk, normalized: with
m > 0 older predictions weigh more (ACT's choice, smoother), with m < 0 newer ones.
"""

from __future__ import annotations

import numpy as np

from stack.executor.blending.buffer import Chunk, ChunkBuffer


def ensemble_weights(n: int, decay: float) -> np.ndarray:
    w = np.exp(-decay * np.arange(n))
    return w / w.sum()


class TemporalEnsemble:
    name = "temporal_ensemble"

    def __init__(self, decay: float) -> None:
        self.decay = float(decay)
        self.buffer = ChunkBuffer()

    def reset(self) -> None:
        self.buffer.clear()

    def add(self, chunk: Chunk) -> None:
        self.buffer.add(chunk)

    def _blend(self, step: int) -> np.ndarray | None:
        active = self.buffer.active(step)
        if not active:
            return None
        covering = [c for c in active if c.obs_step <= step <= c.last_step]
        if not covering:  # all chunks ran out: hold the newest one's last action
            return active[-1].at(step)
        w = ensemble_weights(len(covering), self.decay)
        return w @ np.stack([c.at(step) for c in covering])

    def target(self, step: int, out: np.ndarray) -> bool:
        self.buffer.drop_superseded(step, keep_covering=True)
        a = self._blend(step)
        if a is None:
            return False
        out[:] = a
        return True

    def planned(self, step: int) -> np.ndarray | None:
        return self._blend(step)
