"""LeRobot v3.0 out and in: the layout (checked by tests/stack/data/lerobot_v3.py), the
round trip demos -> LeRobot -> demos, and training from an export as from the demos."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from stack.cli import main
from stack.data.dataset import DatasetInfo, complete_episodes, load_episode
from stack.data.lerobot.export import export_lerobot
from stack.data.lerobot.reader import read_lerobot
from stack.train.data import BatchOrder, DemoData
from stack.train.metrics import read_metrics
from tests.stack.data.lerobot_v3 import problems
from tests.stack.train.conftest import CAMERAS, SIZE, args, write_config, write_dataset

STREAMS = ("frame_step", "rgb", "depth", "state", "action", "target")


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("demos") / "fold", range(100, 104))


@pytest.fixture(scope="module")
def export(demos, tmp_path_factory):
    # a small file size: the four episodes spread over two data and video files
    return export_lerobot(demos, tmp_path_factory.mktemp("lr") / "fold", file_mb=0.15).out


def test_export_conforms_to_the_v3_layout(export):
    assert problems(export) == []
    info = json.loads((export / "meta/info.json").read_text())
    feats = info["features"]
    assert info["codebase_version"] == "v3.0" and info["fps"] == 25  # 50 Hz, every 2nd step
    assert {f"observation.images.{c}" for c in CAMERAS} <= set(feats)
    assert feats["observation.state"]["names"][0] == "left_waist"
    assert feats["action"]["shape"] == [14] and feats["observation.depth.cam_high"] == {
        "dtype": "uint16", "shape": [SIZE, SIZE], "names": ["height", "width"],
        "info": {"unit": "mm", "no_reading": 0}}
    eps = pq.read_table(export / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    files = [e["videos/observation.images.cam_high/file_index"] for e in eps]
    assert files == [0, 0, 1, 1]  # several episodes per file, then the next file
    assert [e["videos/observation.images.cam_high/from_timestamp"] for e in eps] == [
        0.0, 12 / 25, 0.0, 12 / 25]
    assert eps[0]["tasks"] == ["fold the cloth"] and eps[0]["seed"] == 100


def test_the_checker_finds_a_broken_layout(export, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(export, bad)
    meta = bad / "meta/episodes/chunk-000/file-000.parquet"
    t = pq.read_table(meta).to_pylist()
    t[1]["videos/observation.images.cam_left_wrist/to_timestamp"] -= 0.04  # one frame short
    t[3]["dataset_from_index"] += 1
    pq.write_table(pa.Table.from_pylist(t), meta)
    found = problems(bad)
    assert any("episode 1 has 11 frames" in p for p in found)
    assert any("episode 3: rows are not index" in p for p in found)


def test_round_trip_gives_back_every_stream(demos, export):
    source = read_lerobot(export)
    assert source.info == DatasetInfo.read(demos)
    for path, ep in zip(complete_episodes(demos), source.episodes, strict=True):
        raw = load_episode(path)
        for k in STREAMS:
            np.testing.assert_array_equal(ep[k], raw[k], err_msg=k)
            assert ep[k].dtype == raw[k].dtype
        assert ep["meta"] == raw["meta"] and ep["prompt"] == "fold the cloth"


def test_lossy_video_is_close_not_equal(demos, tmp_path):
    """h264 4:2:0 changes pixels (colour is subsampled): how much, on these frames."""
    lossy = export_lerobot(demos, tmp_path / "h264", codec="h264").out
    assert problems(lossy) == []
    got = np.concatenate([e["rgb"] for e in read_lerobot(lossy).episodes]).astype(int)
    want = np.concatenate([load_episode(p)["rgb"] for p in complete_episodes(demos)])
    err = np.abs(got - want)
    assert 0 < err.mean() < 4.0, err.mean()  # measured 2.2 grey levels (max 90) here


def test_training_from_lerobot_is_training_from_the_demos(demos, export, tmp_path):
    kw = dict(cameras=tuple(CAMERAS), image_size=SIZE, horizon=6, state_dim=14, action_dim=14,
              use_depth=True)
    a, b = DemoData([demos], **kw), DemoData([f"lerobot:{export}"], **kw)
    ids = BatchOrder(len(a), 8, 0).at(0)
    x, y = a.batch(ids), b.batch(ids)
    for cam in CAMERAS:
        assert torch.equal(x["images"][cam], y["images"][cam])
        assert torch.equal(x["depth"][cam], y["depth"][cam])
    for k in ("state", "actions", "depth_valid"):
        assert torch.equal(x[k], y[k]), k
    assert x["prompt"] == y["prompt"] and a.stats() == b.stats()
    torch.set_num_threads(1)
    from stack.commands.train import train_command

    cfg = write_config(tmp_path / "train.yaml", steps=2, checkpoint_every=2)
    assert train_command(args(demos, cfg, tmp_path / "demos-run")) == 0
    assert train_command(args(f"lerobot:{export}", cfg, tmp_path / "lr-run")) == 0
    loss = [[r["loss"] for r in read_metrics(tmp_path / run)] for run in ("demos-run", "lr-run")]
    assert loss[0] == loss[1] and len(loss[0]) == 2


def test_import_writes_a_demos_dataset(demos, export, tmp_path):
    out = tmp_path / "back"
    run = subprocess.run([sys.executable, "-m", "stack.cli", "data", "import", str(export),
                          str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert DatasetInfo.read(out) == DatasetInfo.read(demos)
    for p, q in zip(complete_episodes(demos), complete_episodes(out), strict=True):
        x, y = load_episode(p), load_episode(q)
        assert x["meta"] == y["meta"] and all(np.array_equal(x[k], y[k]) for k in STREAMS)


def test_bad_input_is_one_line_and_writes_nothing(demos, export, tmp_path, capsys):
    def stack(*argv: str) -> tuple[int, str]:
        code = main(list(argv))
        return code, capsys.readouterr().err

    code, err = stack("data", "export", str(demos), str(export))  # exists
    assert code == 2 and "already exists" in err
    old = tmp_path / "v21"
    (old / "meta").mkdir(parents=True)
    (old / "meta/info.json").write_text(json.dumps({"codebase_version": "v2.1"}))
    code, err = stack("data", "import", str(old), str(tmp_path / "x"))
    assert code == 2 and "v2.1" in err and "convert" in err
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.partial").exists()
    odd = tmp_path / "odd"
    shutil.copytree(demos, odd)
    info = json.loads((odd / "dataset.json").read_text())
    (odd / "dataset.json").write_text(json.dumps({**info, "stride": 3}))
    code, err = stack("data", "export", str(odd), str(tmp_path / "y"))
    assert code == 2 and "whole frames per second" in err
    assert not (tmp_path / "y").exists() and not (tmp_path / "y.partial").exists()


def test_a_foreign_dataset_letterboxes_to_the_policy(export, tmp_path):
    """A LeRobot dataset that is not ours (no control.* features, no provenance): its rows
    are frames, its action the command, its frames resized to the size asked for."""
    other = tmp_path / "other"
    shutil.copytree(export, other)
    info = json.loads((other / "meta/info.json").read_text())
    del info["core_vla_stack"]
    for k in ("control.action", "control.target", "observation.depth.cam_high"):
        del info["features"][k]
    (other / "meta/info.json").write_text(json.dumps(info))
    src = read_lerobot(other, image_size=16)
    ep = src.episodes[0]
    assert src.info.stride == 1 and src.info.fps == 25 and src.info.prompt == "fold the cloth"
    assert ep["rgb"].shape == (12, 3, 16, 16, 3) and ep["action"].shape == (12, 14)
    assert not ep["depth"][:, 0].any() and ep["depth"][:, 1].any()
