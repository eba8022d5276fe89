"""Training metrics: one JSON object per logged window in OUT/metrics.jsonl, the same
scalars in OUT/train.rrd (Rerun, `rerun: true`, the default), and OUT/train.png.

A resumed run drops the lines logged after the checkpoint it resumes from (they are
about to be trained again), so the file always reads as one uninterrupted run; the
Rerun file cannot be appended to, so it is written anew and the kept lines replayed:
the curves go on from where the run stopped.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

METRICS = "metrics.jsonl"
RECORDING = "train.rrd"


def read_metrics(out: str | Path) -> list[dict[str, Any]]:
    path = Path(out) / METRICS
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            break  # a line cut short by a crash: everything after it is gone too
    return rows


class MetricsLog:
    def __init__(self, out: Path, start_step: int, rerun: bool) -> None:
        self.path = out / METRICS
        self.rows = [r for r in read_metrics(out) if r.get("step", 0) <= start_step]
        tmp = self.path.with_name(METRICS + ".partial")
        tmp.write_text("".join(json.dumps(r) + "\n" for r in self.rows))
        os.replace(tmp, self.path)  # a crash here keeps the old lines, not half of them
        self._file = self.path.open("a")
        self._rr = None
        if rerun:
            from stack.train.rrd import TrainRecording  # Rerun only when asked for

            self._rr = TrainRecording(out / RECORDING)
            for r in self.rows:
                self._rr.log(r)

    def log(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        self._file.write(json.dumps(row) + "\n")
        self._file.flush()
        if self._rr is not None:
            self._rr.log(row)

    def plot(self, title: str) -> None:
        """OUT/train.png from every row so far (kept ones of earlier runs too)."""
        if self.rows:
            from stack.train.plot import PLOT, plot  # matplotlib only when drawing

            plot(self.rows, self.path.with_name(PLOT), title)

    def close(self) -> None:
        self._file.close()
        if self._rr is not None:
            self._rr.close()
            self._rr = None
