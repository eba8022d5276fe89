"""`stack train`: it learns, it is deterministic, it resumes exactly, it refuses bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

import policy
from stack.commands.train import train_command
from stack.errors import UserError
from stack.recorder.readback import Recording
from stack.train import metrics as metrics_mod
from stack.train.data import DemoData
from stack.train.metrics import read_metrics
from tests.stack.train.conftest import SMALL, args, write_config

KEYS = ("loss", "fm", "sel", "moe", "grad_norm", "z_mod_rate", "lr")


def rows(out):
    return [{k: r[k] for k in ("step", *KEYS)} for r in read_metrics(out)]


def _rrd_steps(out):
    return Recording(out / "train.rrd").steps("/train/loss/fm", "Scalars:scalars")


def weights(path):
    return load_file(str(path / "model.safetensors"))


@pytest.fixture(scope="module")
def baseline(dataset, tmp_path_factory):
    """6 steps, checkpoints at 3 and 6, uninterrupted; EMA and shifts on (both must resume)."""
    root = tmp_path_factory.mktemp("baseline")
    cfg = write_config(root / "train.yaml", ema=0.9, augment_shift=2)
    assert train_command(args(dataset, cfg, root / "out")) == 0
    return cfg, root / "out"


def test_run_layout_metrics_and_metadata(baseline, dataset):
    _, out = baseline
    got = read_metrics(out)
    assert [r["step"] for r in got] == [1, 2, 3, 4, 5, 6]
    r = got[-1]
    assert set(r["lr"]) == {"action", "backbone", "base"}
    assert r["core_layers"] == [0, 2] and len(r["expert_util"]) == 2
    for util in r["expert_util"]:  # fractions of the selected tokens over the experts
        assert abs(sum(util) - 1.0) < 1e-5
    assert got[0]["lr"]["action"] == pytest.approx(5e-4)  # warmup 2 steps to 1e-3
    assert got[-1]["lr"]["action"] < got[2]["lr"]["action"]  # cosine on the way down
    ckpts = sorted(p.name for p in (out / "checkpoints").iterdir())
    assert ckpts == ["step_0000003", "step_0000006"]
    p = policy.load(out / "final")
    meta = p.meta
    assert meta["command"].startswith("stack train --data ")
    assert meta["data"][0]["seed_ranges"] == [[100, 103]] and meta["step"] == 6
    assert meta["train_config"]["policy_overrides"]["dit_dim"] == SMALL["dit_dim"]
    data = DemoData([dataset], p.cameras, p.image_size, p.horizon, 14, 14, True)
    np.testing.assert_allclose(
        p.model.stats()["actions"]["mean"], data.stats()["actions"]["mean"], rtol=1e-6
    )


def test_same_seed_same_run(baseline, dataset, tmp_path):
    cfg, out = baseline
    assert train_command(args(dataset, cfg, tmp_path / "again")) == 0
    assert rows(tmp_path / "again") == rows(out)
    a, b = weights(out / "final"), weights(tmp_path / "again" / "final")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_resume_continues_exactly(baseline, dataset, tmp_path, monkeypatch):
    cfg, out = baseline
    real_log = metrics_mod.MetricsLog.log

    def crash_after_step_5(self, row):
        real_log(self, row)
        if row["step"] == 5:  # past the checkpoint at 3: steps 4-5 must be trained again
            raise KeyboardInterrupt

    monkeypatch.setattr(metrics_mod.MetricsLog, "log", crash_after_step_5)
    with pytest.raises(KeyboardInterrupt):
        train_command(args(dataset, cfg, tmp_path / "run"))
    monkeypatch.undo()
    assert [r["step"] for r in read_metrics(tmp_path / "run")] == [1, 2, 3, 4, 5]
    assert _rrd_steps(tmp_path / "run") == [1, 2, 3, 4, 5]  # closed despite the Ctrl-C
    with pytest.raises(UserError, match="pass --resume"):
        train_command(args(dataset, cfg, tmp_path / "run"))
    assert train_command(args(dataset, cfg, tmp_path / "run", resume=True)) == 0
    assert rows(tmp_path / "run") == rows(out)  # the same loss sequence, line for line
    assert _rrd_steps(tmp_path / "run") == [1, 2, 3, 4, 5, 6]  # the curves go on, not over
    fm = Recording(tmp_path / "run" / "train.rrd").column("/train/loss/fm", "Scalars:scalars")
    assert [v[0] for v in fm] == pytest.approx([r["fm"] for r in rows(out)], rel=1e-6)
    a, b = weights(out / "final"), weights(tmp_path / "run" / "final")
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(UserError, match="trained with lr_action"):
        train_command(args(dataset, cfg, tmp_path / "run", "lr_action=0.1", resume=True))
    fewer = _broken_copy(dataset, tmp_path)
    shutil.rmtree(sorted((fewer / "episodes").glob("s*"))[-1])
    with pytest.raises(UserError, match="other episodes"):
        train_command(args(fewer, cfg, tmp_path / "run", resume=True))


def test_training_reduces_the_loss(dataset, tmp_path):
    cfg = write_config(
        tmp_path / "train.yaml",
        steps=40,
        batch=8,
        checkpoint_every=40,
        log_every=10,
        lr_action=3e-3,
        lr_backbone=3e-3,
        lr_base=3e-3,
        val_episodes=1,
        val_every=20,
        val_batches=2,
        policy_overrides={"p_drop": 0.0},
    )
    assert train_command(args(dataset, cfg, tmp_path / "out")) == 0
    got = read_metrics(tmp_path / "out")
    assert [r["step"] for r in got if "val_fm" in r] == [20, 40]
    assert all("val_fm_no_depth" in r for r in got if "val_fm" in r)
    final = policy.load(tmp_path / "out" / "final")
    assert final.meta["data"][0]["seed_ranges"] == [[100, 102]]  # the last episode held out
    assert final.meta["validation_data"][0]["seed_ranges"] == [[103, 103]]
    trained = final.model
    pcfg = trained.cfg
    fresh = policy.build(pcfg, seed=0)
    data = DemoData([dataset], pcfg.cameras, pcfg.image_size, pcfg.horizon, 14, 14, True)
    fresh.set_stats(data.stats())
    batch = data.batch(np.arange(len(data)))

    def fm(model):  # the same noise and flow times for both models
        with torch.no_grad():
            return np.mean(
                [
                    float(model.loss(batch, torch.Generator().manual_seed(s))[1]["fm"])
                    for s in range(3)
                ]
            )

    before, after = fm(fresh), fm(trained)
    assert after < 0.6 * before, (before, after)


def test_the_paper_recipe_dense_then_core_with_ema(dataset, tmp_path):
    dense_cfg = write_config(
        tmp_path / "dense.yaml", policy="dense_tiny", steps=2, checkpoint_every=2
    )
    assert train_command(args(dataset, dense_cfg, tmp_path / "dense")) == 0
    dense = policy.load(tmp_path / "dense" / "final")
    assert dense.config.dense and not dense.uses_depth
    core_cfg = write_config(
        tmp_path / "core.yaml",
        init=str(tmp_path / "dense" / "final"),
        steps=2,
        checkpoint_every=2,
        ema=0.5,
    )
    assert train_command(args(dataset, core_cfg, tmp_path / "core")) == 0
    core = policy.load(tmp_path / "core" / "final")
    assert not core.config.dense and core.uses_depth
    assert core.meta["train_config"]["init"].endswith("dense/final")
    lineage = core.meta["init_from"]  # the dense stage's recipe travels with the CoRE one
    assert lineage["path"].endswith("dense/final") and lineage["step"] == 2
    assert lineage["command"].startswith("stack train") and lineage["data"] == core.meta["data"]
    # the converted model started from the dense weights, not from a fresh init
    key = "backbone.patch.weight"
    fresh = policy.build(core.config, seed=0).state_dict()[key]
    w_core, w_dense = core.model.state_dict()[key], dense.model.state_dict()[key]
    assert (w_core - w_dense).abs().max() < (w_core - fresh).abs().max()
    # EMA on: the shipped weights are the average, the raw weights sit in the trainer state
    raw = load_file(str(tmp_path / "core" / "checkpoints" / "step_0000002" / "trainer.safetensors"))
    assert not torch.equal(raw[f"model.{key}"], w_core)
    obs = {
        "images": {c: np.zeros((32, 32, 3), np.uint8) for c in core.cameras},
        "depth": {c: np.full((32, 32), 0.7, np.float32) for c in core.cameras},
        "state": np.zeros(14, np.float32),
        "prompt": "fold the cloth",
    }
    assert np.isfinite(core.infer(obs, z_mod=1)["actions"]).all()
    with pytest.raises(UserError, match="cannot start"):
        bad = write_config(
            tmp_path / "bad.yaml", policy="dense_tiny", init=str(tmp_path / "core" / "final")
        )
        train_command(args(dataset, bad, tmp_path / "bad"))


BAD_SETS = {  # cases that are one bad --set
    "cameras": "policy_overrides.cameras=[cam_high, cam_top]",
    "image_size": "policy_overrides.image_size=64",
    "config_key": "bogus=1",
    "policy_key": "policy_overrides.bogus=1",
    "bad_value": "steps=0",
    "all_held_out": "val_episodes=4",
}


def _broken_copy(dataset, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(dataset, broken)
    return broken


@pytest.mark.parametrize(
    "case, match",
    [
        ("no_folder", "is not a folder"),
        ("not_dataset", "is not a demo dataset"),
        ("wrong_version", "regenerate the dataset"),
        ("no_episodes", "holds no complete episode"),
        ("corrupt_episode", "is unreadable"),
        ("cameras", "missing cam_top"),
        ("image_size", "regenerate with `stack demos --image-size 64`"),
        ("config_key", "unknown key 'bogus'"),
        ("policy_key", "unknown key 'bogus'"),
        ("bad_value", "steps must be >= 1"),
        ("all_held_out", "leaves no episode to train on"),
        ("unknown_config", "unknown train 'nope'"),
    ],
)
def test_bad_input_is_one_clear_error(case, match, dataset, tmp_path):
    data, sets = dataset, []
    config = write_config(tmp_path / "train.yaml")
    if case == "no_folder":
        data = tmp_path / "missing"
    elif case == "not_dataset":
        data = tmp_path / "empty"
        data.mkdir()
    elif case == "wrong_version":
        data = _broken_copy(dataset, tmp_path)
        info = json.loads((data / "dataset.json").read_text())
        (data / "dataset.json").write_text(json.dumps({**info, "version": 99}))
    elif case == "no_episodes":
        data = _broken_copy(dataset, tmp_path)
        shutil.rmtree(data / "episodes")
    elif case == "corrupt_episode":
        data = _broken_copy(dataset, tmp_path)
        rgb = sorted((data / "episodes").glob("s*"))[1] / "rgb.npy"
        rgb.write_bytes(rgb.read_bytes()[:300])
    elif case in BAD_SETS:
        sets = [BAD_SETS[case]]
    elif case == "unknown_config":
        config = "nope"
    with pytest.raises(UserError, match=match) as err:
        train_command(args(data, config, tmp_path / "out", *sets))
    assert "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()  # nothing half-written, not even the folder


def test_ema_warms_up_then_holds_its_decay():
    from torch.optim.swa_utils import AveragedModel

    from stack.train.trainer import ema_update

    lin = torch.nn.Linear(2, 1, bias=False)
    ema = AveragedModel(lin, multi_avg_fn=ema_update(0.25), use_buffers=True)
    seen = []
    for v in (1.0, 2.0, 3.0, 4.0):
        with torch.no_grad():
            lin.weight.fill_(v)
        ema.update_parameters(lin)
        seen.append(ema.module.weight[0, 0].item())
    # a copy, then decay (1+1)/(10+1) = 2/11, then 3/12 = 0.25, then min(0.25, 4/13) = 0.25
    w2 = 2 / 11 * 1.0 + 9 / 11 * 2.0
    w3 = 0.25 * w2 + 0.75 * 3.0
    assert seen == pytest.approx([1.0, w2, w3, 0.25 * w3 + 0.75 * 4.0])
