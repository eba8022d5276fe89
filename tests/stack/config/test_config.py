"""The typed config loader: strict keys and types, dotted overrides, clear errors."""

from dataclasses import dataclass, field
from typing import Literal

import pytest

from stack import config
from stack.errors import UserError


@dataclass
class Inner:
    gain: float = 1.0
    mode: Literal["a", "b"] = "a"


@dataclass
class Outer:
    name: str
    steps: int = 10
    inner: Inner = field(default_factory=Inner)
    weights: list[float] = field(default_factory=list)


def _write(tmp_path, text):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


def test_loads_nested_typed_values(tmp_path):
    cfg = config.load(Outer, _write(tmp_path, "name: x\ninner: {gain: 2}\nweights: [1, 2.5]\n"))
    assert cfg == Outer(name="x", inner=Inner(gain=2.0), weights=[1.0, 2.5])
    assert isinstance(cfg.inner.gain, float)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name: x\nstepz: 3\n", "unknown key 'stepz'"),
        ("name: x\nsteps: three\n", "'steps' must be an integer"),
        ("name: x\nsteps: true\n", "'steps' must be an integer"),
        ("name: x\ninner: {mode: c}\n", "'inner.mode' must be one of a, b"),
        ("steps: 3\n", "missing required key 'name'"),
        ("name: [unclosed\n", "not valid YAML at line 2"),
        ("- just\n- a list\n", "must hold a mapping"),
        ("name: x\n1: 2\nfoo: 3\n", "unknown key '1'"),  # keys of mixed types
        ("name: x\ninner: {gain: .nan}\n", "'inner.gain' must be a finite number"),
        ("name: x\nweights: [1, .inf]\n", "'weights[1]' must be a finite number"),
        ("name: x\ninner: {gain: " + "9" * 400 + "}\n", "'inner.gain' must be a finite number"),
    ],
)
def test_bad_files_are_one_clear_error(tmp_path, text, message):
    with pytest.raises(UserError, match=message.replace("[", r"\[")) as err:
        config.load(Outer, _write(tmp_path, text))
    assert "\n" not in str(err.value)


def test_overrides_by_dotted_path(tmp_path):
    path = _write(tmp_path, "name: x\n")
    cfg = config.load(Outer, path, ["inner.gain=0.5", "steps=4", "weights=[1, 2]"])
    assert (cfg.inner.gain, cfg.steps, cfg.weights) == (0.5, 4, [1.0, 2.0])


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("inner.gian=1", "unknown key 'gian' in inner"),
        ("stepz=1", "unknown key 'stepz'"),
        ("steps.x=1", "'steps' has no sub-keys"),
        ("noequals", "malformed"),
        ("steps=abc", "'steps' must be an integer"),
    ],
)
def test_bad_overrides(tmp_path, override, message):
    with pytest.raises(UserError, match=message):
        config.load(Outer, _write(tmp_path, "name: x\n"), [override])


def test_scientific_notation_override_is_a_number(tmp_path):
    cfg = config.load(Outer, _write(tmp_path, "name: x\n"), ["inner.gain=1e-3"])
    assert cfg.inner.gain == 1e-3


def test_missing_file(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        config.load(Outer, tmp_path / "nope.yaml")


def test_unknown_named_config_lists_choices():
    with pytest.raises(UserError, match="choose one of .*fold"):
        config.named_config("tasks", "folding")


def test_task_prompts_are_the_twins_instructions():
    # The stack feeds the policy its task config's prompt; a twin task states its own
    # (twin.World.task.prompt): they must not drift apart
    import twin.tasks
    from stack.setup.run_config import load_run_config

    for name in twin.tasks.names():
        task = load_run_config("aloha_twin", name).task
        assert task.prompt == twin.tasks.task_class(name).prompt, name
