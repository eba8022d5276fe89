"""Open loop (openpi's way): run the newest usable chunk; switch when the next one is usable."""

from __future__ import annotations

import numpy as np

from stack.executor.blending.buffer import Chunk, ChunkBuffer


class OpenLoop:
    name = "open_loop"

    def __init__(self) -> None:
        self.buffer = ChunkBuffer()

    def reset(self) -> None:
        self.buffer.clear()

    def add(self, chunk: Chunk) -> None:
        self.buffer.add(chunk)

    def target(self, step: int, out: np.ndarray) -> bool:
        """Write the target for `step` into `out`; False when no chunk is usable yet."""
        self.buffer.drop_superseded(step, keep_covering=False)
        c = self.buffer.newest_active(step)
        if c is None:
            return False
        out[:] = c.at(step)
        return True

    def planned(self, step: int) -> np.ndarray | None:
        """What will run at a future `step` if no new chunk arrives (chunks in flight included)."""
        c = self.buffer.newest_active(step)
        return None if c is None else c.at(step)
