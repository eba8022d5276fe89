"""Receding-horizon blending: which target each control step takes from the chunks.

One strategy per module; all share the chunk buffer in `buffer.py`.
"""

from stack.executor.blending.buffer import Chunk, ChunkBuffer
from stack.executor.blending.open_loop import OpenLoop
from stack.executor.blending.rtc import RealTimeChunking, prefix_weights
from stack.executor.blending.temporal_ensemble import TemporalEnsemble

__all__ = [
    "Chunk",
    "ChunkBuffer",
    "OpenLoop",
    "RealTimeChunking",
    "TemporalEnsemble",
    "make_blender",
    "prefix_weights",
]


def make_blender(strategy: str, ensemble_decay: float = 0.01, rtc_schedule: str = "exp"):
    if strategy == "open_loop":
        return OpenLoop()
    if strategy == "temporal_ensemble":
        return TemporalEnsemble(ensemble_decay)
    if strategy == "rtc":
        return RealTimeChunking(rtc_schedule)
    raise ValueError(f"unknown strategy {strategy!r}: use open_loop, temporal_ensemble or rtc")
