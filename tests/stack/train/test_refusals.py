"""`stack train` refuses bad input through the CLI: exit 2, one line, nothing written."""

from __future__ import annotations

import json
import math
import shutil

import pytest

from stack.cli import main
from stack.data.dataset import DatasetInfo
from stack.errors import UserError
from stack.train.config import TrainConfig
from stack.train.metrics import read_metrics
from tests.stack.train.conftest import write_config


def train(data, config, out, *extra: str) -> list[str]:
    argv = ["train", "--data", str(data), "--config", str(config), "--out", str(out)]
    return [*argv, "--no-progress", *extra]


def refused(capsys, argv: list[str], match: str) -> str:
    """Run the CLI; it must exit 2 with one `stack: error:` line that says `match`."""
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("stack: error: ") and err.count("\n") == 1, err
    assert match in err, err
    return err


@pytest.mark.parametrize(
    "setting, match",
    [
        ("lr_action=.inf", "finite number"),
        ("min_lr=.nan", "finite number"),
        ("weight_decay=-.inf", "finite number"),
        ("clip=.inf", "finite number"),
        ("device=cudaX", "device must be auto, cpu, cuda or cuda:N"),
        ("device=cuda:-1", "device must be auto, cpu, cuda or cuda:N"),
        ("device=meta", "device must be auto, cpu, cuda or cuda:N"),
    ],
)
def test_bad_setting_is_refused_before_the_output_folder_exists(
    setting, match, dataset, tmp_path, capsys
):
    config = write_config(tmp_path / "train.yaml")
    refused(capsys, train(dataset, config, tmp_path / "out", "--set", setting), match)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "field, value",
    [
        ("lr_action", math.inf),
        ("lr_backbone", math.nan),
        ("lr_base", math.inf),
        ("min_lr", math.nan),
        ("weight_decay", math.inf),
        ("clip", math.inf),
        ("state_noise", math.nan),
        ("betas", (0.9, math.nan)),
    ],
)
def test_train_config_wants_finite_numbers(field, value):
    # Built in code, not from YAML: the dataclass itself must refuse.
    with pytest.raises(ValueError, match=f"{field} must be a finite number"):
        TrainConfig(**{field: value})


@pytest.mark.parametrize("device", ["auto", "cpu", "cuda", "cuda:0", "cuda:3"])
def test_train_config_takes_the_documented_devices(device):
    assert TrainConfig(device=device).device == device


@pytest.mark.parametrize(
    "content, match",
    [
        (b"[1]", "is not a JSON object of dataset fields"),
        (b'"fold"', "is not a JSON object of dataset fields"),
        (b'{"format": "\xff\xfe"}', "is not UTF-8 text"),
    ],
)
def test_bad_dataset_json_is_one_line(content, match, dataset, tmp_path, capsys):
    data = tmp_path / "data"
    shutil.copytree(dataset, data)
    (data / "dataset.json").write_bytes(content)
    config = write_config(tmp_path / "train.yaml")
    err = refused(capsys, train(data, config, tmp_path / "out"), match)
    assert str(data / "dataset.json") in err and "stack demos" in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(UserError, match=match):
        DatasetInfo.read(data)


def test_a_dataset_error_leaves_no_output_folder(dataset, tmp_path, capsys):
    data = tmp_path / "data"
    shutil.copytree(dataset, data)
    shutil.rmtree(data / "episodes")
    config = write_config(tmp_path / "train.yaml")
    refused(capsys, train(data, config, tmp_path / "out"), "holds no complete episode")
    assert not (tmp_path / "out").exists()


def _earlier_run(out, final: bool) -> dict:
    """An --out as a finished run leaves it once its step checkpoints are deleted."""
    out.mkdir()
    files = {out / "metrics.jsonl": b'{"step": 6, "loss": 0.5}\n'}
    if final:
        (out / "final").mkdir()
        files[out / "final" / "model.safetensors"] = b"the earlier model"
    for path, content in files.items():
        path.write_bytes(content)
    return files


@pytest.mark.parametrize("resume", [False, True])
def test_a_finished_run_is_never_overwritten(resume, dataset, tmp_path, capsys):
    out = tmp_path / "out"
    files = _earlier_run(out, final=True)
    config = write_config(tmp_path / "train.yaml")
    argv = train(dataset, config, out, *(["--resume"] if resume else []))
    refused(capsys, argv, "holds a finished training run (final/)")
    assert all(p.read_bytes() == c for p, c in files.items())
    assert sorted(p.name for p in out.iterdir()) == ["final", "metrics.jsonl"]


def test_earlier_metrics_need_resume_which_starts_over(dataset, tmp_path, capsys):
    # A run stopped before its first checkpoint leaves only metrics.jsonl behind.
    out = tmp_path / "out"
    files = _earlier_run(out, final=False)
    config = write_config(tmp_path / "train.yaml", steps=2, checkpoint_every=2)
    refused(capsys, train(dataset, config, out), "(metrics.jsonl): pass --resume")
    assert all(p.read_bytes() == c for p, c in files.items())
    assert main(train(dataset, config, out, "--resume")) == 0
    assert [r["step"] for r in read_metrics(out)] == [1, 2]
    assert (out / "final" / "model.safetensors").is_file()
    assert json.loads((out / "final" / "config.json").read_text())
