"""train.rrd: the training curves in Rerun (`stack review runs/train/X/train.rrd`).

Timeline `step`. `/train/loss/{loss,fm,sel,moe}` per log window, `/train/val/{fm,
fm_no_depth}` at validation steps, `/train/lr/<group>`, `/train/grad_norm`,
`/train/z_mod_rate`, `/train/steps_per_s`, `/train/experts/layer<N>` (one series per
expert). The default blueprint puts the training loss beside the held-out loss.
"""

from __future__ import annotations

import uuid
from pathlib import Path
from typing import Any

import rerun as rr
import rerun.blueprint as rrb

from stack.recorder import streams

APPLICATION_ID = "core_vla_stack_train"
TIMELINE = "step"


def blueprint() -> rrb.Blueprint:
    def view(name: str, *contents: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(name=name, origin="/train", contents=list(contents))

    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                view("flow-matching loss: train and held-out (with / without depth)",
                     "/train/loss/fm", "/train/val/**"),
                view("training loss and its parts", "/train/loss/**"),
            ),
            rrb.Horizontal(
                view("learning rate per group", "/train/lr/**"),
                view("gradient norm (before clipping)", "/train/grad_norm"),
                view("z_mod rate (share of samples with depth)", "/train/z_mod_rate"),
            ),
            rrb.Horizontal(
                view("expert utilization per CoRE layer", "/train/experts/**"),
                view("steps per second", "/train/steps_per_s"),
            ),
            row_shares=[5, 3, 3],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )


class TrainRecording:
    """One run's train.rrd, written as it trains (a crash leaves what was logged)."""

    def __init__(self, path: Path) -> None:
        self._rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
        streams.save(self._rec, path, blueprint(), APPLICATION_ID)

    def log(self, row: dict[str, Any]) -> None:
        s = self._rec
        s.set_time(TIMELINE, sequence=int(row["step"]))
        for key in ("loss", "fm", "sel", "moe"):
            s.log(f"/train/loss/{key}", rr.Scalars(row[key]))
        for key in ("val_fm", "val_fm_no_depth"):
            if key in row:
                s.log(f"/train/val/{key[4:]}", rr.Scalars(row[key]))
        for part, lr in row["lr"].items():
            s.log(f"/train/lr/{part}", rr.Scalars(lr))
        for key in ("grad_norm", "z_mod_rate", "steps_per_s"):
            s.log(f"/train/{key}", rr.Scalars(row[key]))
        for layer, util in zip(row["core_layers"], row["expert_util"], strict=True):
            s.log(f"/train/experts/layer{layer}", rr.Scalars(util))

    def close(self) -> None:
        self._rec.flush(timeout_sec=5.0)
        self._rec.disconnect()  # the footer: a complete file
        del self._rec
        streams.release()  # Rerun 0.41 keeps a dropped stream's threads until this
