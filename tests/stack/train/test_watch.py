"""Training you can watch: train.rrd (curves and their layout, opened by `stack review`),
train.png, and the held-out loss with depth and without."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from stack.commands.review import check_recording
from stack.commands.train import train_command
from stack.recorder.readback import Recording
from stack.train import load_train_config, prepare
from stack.train.metrics import read_metrics
from stack.train.rrd import TrainRecording
from stack.train.trainer import validate
from tests.stack.train.conftest import args, write_config

SCALARS = "Scalars:scalars"


def test_curves_in_rerun_and_a_plot(dataset, tmp_path):
    cfg = write_config(tmp_path / "train.yaml", val_episodes=1, val_every=3, val_batches=1)
    assert train_command(args(dataset, cfg, tmp_path / "out")) == 0
    rows = read_metrics(tmp_path / "out")
    held = [r for r in rows if "val_fm" in r]
    assert [r["step"] for r in held] == [3, 6]
    assert all(r["val_fm"] != r["val_fm_no_depth"] for r in held)
    rrd = check_recording(str(tmp_path / "out" / "train.rrd"))  # what `stack review` checks
    rec = Recording(rrd)
    assert len(rec.blueprints) == 1
    assert rec.steps("/train/loss/fm", SCALARS) == [1, 2, 3, 4, 5, 6]
    assert rec.steps("/train/val/fm_no_depth", SCALARS) == [3, 6]
    got = [v[0] for v in rec.column("/train/val/fm", SCALARS)]
    np.testing.assert_allclose(got, [r["val_fm"] for r in held], rtol=1e-6)
    assert {"/train/lr/action", "/train/experts/layer2", "/train/grad_norm"} <= rec.entity_paths()
    png = tmp_path / "out" / "train.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert not list((tmp_path / "out").glob("*.partial*"))


def test_held_out_with_depth_is_not_diluted_by_modality_dropout(dataset, tmp_path):
    """With p_drop 0.99 nearly every training sample loses its depth; the held-out loss
    'with depth' must still see it (it was the same as without, sample for sample)."""
    cfg, _ = load_train_config(str(write_config(
        tmp_path / "t.yaml", val_episodes=1, val_batches=1, policy_overrides={"p_drop": 0.99})))
    run = prepare(cfg, [str(dataset)], tmp_path / "out", False, {})
    first = validate(run)
    assert first == validate(run)  # fixed samples, noise and flow times
    assert abs(first["val_fm"] - first["val_fm_no_depth"]) > 1e-4, first


def _threads() -> int:
    return len(os.listdir("/proc/self/task"))


def test_train_recordings_free_their_threads(tmp_path: Path):
    row = {"step": 1, "loss": 1.0, "fm": 0.9, "sel": 0.1, "moe": 0.0, "lr": {"action": 1e-4},
           "grad_norm": 1.0, "z_mod_rate": 0.8, "steps_per_s": 2.0, "core_layers": [0],
           "expert_util": [[0.5, 0.5]]}
    counts = []
    for i in range(6):
        rec = TrainRecording(tmp_path / f"t{i}.rrd")
        rec.log(row)
        rec.close()
        counts.append(_threads())
    # Unreleased, each stream keeps 4 threads (+20 here); 2 of slack for other threads
    # (torch's, a finished test's) coming and going meanwhile.
    assert counts[-1] <= counts[1] + 2, counts
