"""Mixing several datasets in a batch (stack/train/mix.py), and what a multi-task run records."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import policy
from stack.commands.train import train_command
from stack.errors import UserError
from stack.recorder.provenance import code_revision
from stack.train.config import TrainConfig
from stack.train.data import BatchOrder
from stack.train.mix import MixedOrder, batch_order, mix_slots
from tests.stack.train.conftest import args, write_config, write_dataset


def test_slots_follow_frames_to_the_power_and_give_every_dataset_one():
    assert mix_slots([1300, 44], 32, 1.0) == [31, 1]
    assert mix_slots([1300, 44], 32, 0.5) == [27, 5]  # sqrt: 36.1 : 6.6
    assert mix_slots([1300, 44], 32, 0.0) == [16, 16]
    assert mix_slots([100000, 1], 32, 1.0) == [31, 1]  # by weight it would get none
    assert sum(mix_slots([7, 3, 5], 10, 0.5)) == 10
    with pytest.raises(UserError, match="cannot give each of 3 datasets a slot"):
        mix_slots([5, 5, 5], 2, 0.5)


def test_mixed_batches_hold_each_datasets_slots_and_resume_statelessly():
    dataset_of = np.array([0] * 40 + [1] * 6)
    order, mix = batch_order(dataset_of, 8, seed=3, power=0.5)
    assert isinstance(order, MixedOrder) and mix["slots"] == [6, 2]
    seen_small = []
    for step in range(9):
        pos = order.at(step)
        assert len(pos) == 8 and np.bincount(dataset_of[pos], minlength=2).tolist() == [6, 2]
        seen_small += [p for p in pos if dataset_of[p] == 1]
    # the small dataset's 6 frames come round once per 3 steps, each once
    assert sorted(seen_small[:6]) == list(range(40, 46))
    fresh, _ = batch_order(dataset_of, 8, seed=3, power=0.5)
    assert np.array_equal(fresh.at(7), order.at(7))  # no history: a resume sees the same
    other, _ = batch_order(dataset_of, 8, seed=4, power=0.5)
    assert not np.array_equal(other.at(0), order.at(0))
    # shuffled after assembly: torchrun's per-rank halves do not split by dataset
    assert any(len(set(dataset_of[order.at(s)[:4]])) == 2 for s in range(5))


def test_power_one_is_the_single_permutation_over_all_frames():
    dataset_of = np.array([0] * 10 + [1] * 5)
    order, mix = batch_order(dataset_of, 4, seed=2, power=1.0)
    assert isinstance(order, BatchOrder) and mix["frames"] == [10, 5]
    assert np.array_equal(order.at(5), BatchOrder(15, 4, 2).at(5))  # as before mixing existed
    with pytest.raises(ValueError, match="mix_power must be in"):
        TrainConfig(mix_power=1.5)


def _manifest_sha(root):
    """The digest as its docstring says `sha256sum dataset.json episodes/*/*` makes it."""
    files = sorted([root / "dataset.json", *(root / "episodes").glob("*/*")])
    lines = "".join(f"{hashlib.sha256(p.read_bytes()).hexdigest()}  "
                    f"{p.relative_to(root).as_posix()}\n" for p in files)
    return hashlib.sha256(lines.encode()).hexdigest()


def test_a_multitask_run_records_its_mix_sources_and_code(tmp_path):
    fold = write_dataset(tmp_path / "fold", range(0, 4), prompt="fold the cloth")
    pick = write_dataset(tmp_path / "pick", range(10, 11), prompt="pick the cucumber")
    cfg = write_config(tmp_path / "t.yaml", steps=2, checkpoint_every=2, mix_power=0.5)
    assert train_command(args([fold, pick], cfg, tmp_path / "out")) == 0
    meta = policy.load(tmp_path / "out" / "final").meta
    mix = meta["data_mix"]
    assert mix["mix_power"] == 0.5 and mix["frames"] == [48, 12] and mix["slots"] == [3, 1]
    src = meta["data_sources"]
    assert [s["path"] for s in src] == [str(fold.resolve()), str(pick.resolve())]
    assert src[0]["sha256"] == _manifest_sha(fold) and src[1]["sha256"] == _manifest_sha(pick)
    assert src[0]["files"] == 1 + 4 * 7  # dataset.json + 6 streams and meta.json per episode
    assert meta["code_revisions"] == [code_revision()]
    assert [d["prompt"] for d in meta["data"]] == ["fold the cloth", "pick the cucumber"]
    # the same episodes with other bytes (re-recorded, edited) do not resume into the run
    assert train_command(args([fold, pick], cfg, tmp_path / "out", "steps=3", resume=True)) == 0
    assert policy.load(tmp_path / "out" / "final").meta["code_revisions"] == [code_revision()]
    state = pick / "episodes" / "s000010" / "state.npy"
    np.save(state, np.load(state) + 0.01)
    with pytest.raises(UserError, match=f"other files than --data {pick.resolve()}"):
        train_command(args([fold, pick], cfg, tmp_path / "out", "steps=4", resume=True))
