"""The chunks the executor holds, indexed by control step.

A chunk computed from the observation at `obs_step` has `actions[k]` for step
`obs_step + k`; it may be used from `active_step` on (inference takes time). Past
its last step a chunk holds its last action: never zeros or a mean.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(eq=False)  # identity: chunks are compared by being the same chunk
class Chunk:
    actions: np.ndarray  # float64[L, 14]
    obs_step: int
    active_step: int

    @property
    def last_step(self) -> int:
        return self.obs_step + len(self.actions) - 1

    def at(self, step: int) -> np.ndarray:
        """The action for `step`, holding the last one past the end."""
        k = min(max(step - self.obs_step, 0), len(self.actions) - 1)
        return self.actions[k]


class ChunkBuffer:
    """Chunks ordered by arrival; the ones no strategy can use any more are dropped."""

    def __init__(self) -> None:
        self.chunks: list[Chunk] = []

    def clear(self) -> None:
        self.chunks.clear()

    def add(self, chunk: Chunk) -> None:
        self.chunks.append(chunk)

    def active(self, step: int) -> list[Chunk]:
        return [c for c in self.chunks if c.active_step <= step]

    def newest_active(self, step: int) -> Chunk | None:
        for c in reversed(self.chunks):
            if c.active_step <= step:
                return c
        return None

    def newest(self) -> Chunk | None:
        return self.chunks[-1] if self.chunks else None

    def drop_superseded(self, step: int, keep_covering: bool) -> None:
        """Forget chunks older than the newest active one (or, with `keep_covering`,
        those that no longer cover `step`, as temporal ensembling still averages them)."""
        newest = self.newest_active(step)
        if newest is None:
            return
        i = self.chunks.index(newest)
        if keep_covering:
            self.chunks[:i] = [c for c in self.chunks[:i] if c.last_step >= step]
        else:
            del self.chunks[:i]
