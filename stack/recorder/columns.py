"""Per-step rows gathered on the writer thread and sent to Rerun as columns.

One `rr.log` call costs tens of microseconds of Python; a control step has dozens of
per-step values (4 joint stages, 6 images, 30 body poses, health scores). Gathering a
few steps and sending each entity as one column (`send_columns`) keeps the writer well
under a millisecond per step. Sparse things (chunks, events, state changes) are logged
directly by the caller.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rerun as rr

from stack.recorder import entities as E


@dataclass
class _Column:
    kind: str  # scalars | jpeg | depth_mm | transform | points | a custom kind
    steps: list[int] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)


class ColumnBuffer:
    """Rows per entity path, sent as columns on `send()`."""

    def __init__(self, stream: rr.RecordingStream) -> None:
        self._stream = stream
        self._columns: dict[str, _Column] = {}
        self._senders: dict[str, Callable[[rr.RecordingStream, list, list], None]] = {}
        self.rows = 0

    def custom(self, kind: str, sender: Callable[[rr.RecordingStream, list, list], None]) -> None:
        """A kind whose rows `sender(stream, indexes, values)` sends itself (e.g. many entities)."""
        self._senders[kind] = sender

    def add(self, path: str, kind: str, step: int, t: float, value: Any) -> None:
        col = self._columns.get(path)
        if col is None:
            col = self._columns[path] = _Column(kind)
        col.steps.append(step)
        col.times.append(t)
        col.values.append(value)
        self.rows += 1

    def send(self) -> None:
        indexes: dict[tuple[int, ...], list[rr.TimeColumn]] = {}  # most entities share steps
        for path, col in self._columns.items():
            if not col.steps:
                continue
            key = tuple(col.steps)
            if key not in indexes:
                indexes[key] = [
                    rr.TimeColumn(E.STEP, sequence=np.asarray(col.steps, dtype=np.int64)),
                    rr.TimeColumn(E.SIM_TIME, duration=np.asarray(col.times, dtype=np.float64)),
                ]
            sender = self._senders.get(col.kind)
            if sender is not None:
                sender(self._stream, indexes[key], col.values)
            else:
                self._stream.send_columns(path, indexes=indexes[key], columns=_components(col))
            col.steps, col.times, col.values = [], [], []
        self.rows = 0


def _components(col: _Column) -> Any:
    n = len(col.values)
    if col.kind == "scalars":
        lengths = [len(v) for v in col.values]
        return rr.Scalars.columns(scalars=np.concatenate(col.values)).partition(lengths)
    if col.kind == "jpeg":
        return rr.EncodedImage.columns(blob=col.values, media_type=["image/jpeg"] * n)
    if col.kind == "depth_mm":  # values: (bytes, (height, width))
        formats = [
            rr.components.ImageFormat(width=w, height=h, channel_datatype="U16")
            for _, (h, w) in col.values
        ]
        return rr.DepthImage.columns(
            buffer=[b for b, _ in col.values], format=formats, meter=[1000.0] * n
        )
    if col.kind == "transform":  # values: (translation[3], quaternion xyzw[4])
        return rr.Transform3D.columns(
            translation=np.stack([v[0] for v in col.values]),
            quaternion=np.stack([v[1] for v in col.values]),
        )
    if col.kind == "points":
        lengths = [len(v) for v in col.values]
        return rr.Points3D.columns(positions=np.concatenate(col.values)).partition(lengths)
    raise ValueError(f"unknown column kind {col.kind!r}")
