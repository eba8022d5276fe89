"""Training metrics: one JSON object per logged window in OUT/metrics.jsonl, and
optionally the same scalars in OUT/train.rrd for people who would rather see than read.

A resumed run drops the lines logged after the checkpoint it resumes from (they are
about to be trained again), so the file always reads as one uninterrupted run; the
Rerun file cannot be appended to, so it is written anew and the kept lines replayed.
"""

from __future__ import annotations

import json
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
        kept = [r for r in read_metrics(out) if r.get("step", 0) <= start_step]
        self.path.write_text("".join(json.dumps(r) + "\n" for r in kept))
        self._file = self.path.open("a")
        self._rr = None
        if rerun:
            import rerun as rr

            self._rr = rr.RecordingStream("core_vla_train")
            self._rr.save(out / RECORDING)
            for r in kept:
                self._scalars(r)

    def log(self, row: dict[str, Any]) -> None:
        self._file.write(json.dumps(row) + "\n")
        self._file.flush()
        if self._rr is not None:
            self._scalars(row)

    def _scalars(self, row: dict[str, Any]) -> None:
        import rerun as rr

        s = self._rr
        s.set_time("step", sequence=int(row["step"]))
        for key in ("loss", "fm", "sel", "moe"):
            s.log(f"train/loss/{key}", rr.Scalars(row[key]))
        for part, lr in row["lr"].items():
            s.log(f"train/lr/{part}", rr.Scalars(lr))
        for key in ("grad_norm", "z_mod_rate", "steps_per_s"):
            s.log(f"train/{key}", rr.Scalars(row[key]))
        for key in ("val_fm", "val_fm_no_depth"):
            if key in row:
                s.log(f"train/val/{key[4:]}", rr.Scalars(row[key]))
        for layer, util in zip(row["core_layers"], row["expert_util"], strict=True):
            s.log(f"train/experts/layer{layer}", rr.Scalars(util))

    def close(self) -> None:
        self._file.close()
        if self._rr is not None:
            self._rr.flush()
            self._rr.disconnect()
