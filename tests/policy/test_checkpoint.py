"""A checkpoint or policy YAML with the wrong shapes or bytes: one PolicyError line, exit 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import policy
from policy.configs import from_dict
from policy.errors import PolicyError
from stack.cli import main

SHIPPED = Path(__file__).parents[2] / "policy/weights/fold_core_tiny"


def bad_checkpoint(tmp_path: Path, **fields) -> Path:
    """A copy of the shipped checkpoint with config.json's top-level fields replaced."""
    d = tmp_path / "ckpt"
    shutil.copytree(SHIPPED, d)
    info = json.loads((d / "config.json").read_text())
    (d / "config.json").write_text(json.dumps({**info, **fields}))
    return d


def refused_by_run(capsys, tmp_path: Path, spec: Path) -> str:
    """`stack run --policy spec`: exit 2, one line, no traceback, no output folder."""
    out = tmp_path / "runs"
    argv = ["run", "--robot", "aloha_twin", "--task", "fold", "--policy", str(spec),
            "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert not out.exists()  # nothing half-written
    return err


@pytest.mark.parametrize("fields, says", [
    ({"config": [1]}, "'config' must be a JSON object"),
    ({"meta": "hello"}, "'meta' must be a JSON object"),
    ({"stats": None}, "'stats' must be a JSON object"),
])
def test_wrong_field_types_are_one_line(capsys, tmp_path, fields, says):
    d = bad_checkpoint(tmp_path, **fields)
    with pytest.raises(PolicyError, match=says):
        policy.load(d)
    err = refused_by_run(capsys, tmp_path, d)
    assert says in err and f"{d}/config.json" in err and "re-save" in err, err


def test_a_config_json_that_is_not_utf8_is_one_line(capsys, tmp_path):
    d = bad_checkpoint(tmp_path)
    (d / "config.json").write_bytes(b"\xff\xfe")
    err = refused_by_run(capsys, tmp_path, d)
    assert f"{d}/config.json is not UTF-8 text" in err, err


def test_a_policy_yaml_that_is_not_utf8_is_one_line(capsys, tmp_path):
    y = tmp_path / "mine.yaml"
    y.write_bytes(b"name: mine\nnotes: caf\xe9\n")  # Latin-1, not UTF-8
    with pytest.raises(PolicyError, match="is not UTF-8 text"):
        policy.load(y)
    err = refused_by_run(capsys, tmp_path, y)
    assert f"policy config {y} is not UTF-8 text: save it as UTF-8" in err, err


def test_from_dict_refuses_a_non_mapping():
    with pytest.raises(PolicyError, match="checkpoint x: must be a mapping .* got list"):
        from_dict([1], where="checkpoint x")


def test_the_shipped_checkpoint_still_loads():
    p = policy.load(SHIPPED)
    assert p.horizon == 50 and isinstance(p.meta, dict)
