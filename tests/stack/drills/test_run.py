"""Drills end to end in the twin, shortened: a real fault through the real loop, judged.

Each episode is cut to just past its fault's bound, so the file stays fast; the full
catalog at full length is `stack drill --all`.
"""

import dataclasses
import json
import shutil

import pytest

from safety.drill import Reaction, judge
from stack import paths
from stack.cli import main
from stack.drills.catalog import load_catalog
from stack.drills.run import run_drill


def shortened(name, duration_s):
    return dataclasses.replace(load_catalog()[name], duration_s=duration_s)


@pytest.fixture(scope="module")
def depth_lost():
    return run_drill(shortened("depth_lost_one", 2.3))


def test_depth_lost_on_one_camera_switches_routing_within_100_ms(depth_lost):
    r = depth_lost.result
    assert r.passed, r.failures
    assert 0 < r.measured["z_mod_off_ms"] <= 100
    assert r.measured["limit_violations"] == 0 and r.measured["false_alarms"] == 0
    assert depth_lost.sim_s == pytest.approx(2.3, abs=0.03)


def test_the_same_episode_fails_a_drill_that_expected_otherwise(depth_lost):
    """A drill must be able to fail: this episode had no hold and kept going."""
    drill, summary = depth_lost.plan.drill, depth_lost.summary
    hold = dataclasses.replace(drill, expect=(Reaction("safe_hold", 0.1),), forbid=())
    r = judge(hold, summary)
    assert not r.passed and "no safe_hold event" in r.failures[0]
    fast = dataclasses.replace(drill, expect=(Reaction("z_mod_off", 0.01),))
    assert "bound 10 ms" in judge(fast, summary).failures[0]
    aborts = dataclasses.replace(drill, outcome="aborts")
    assert "expected it to abort" in judge(aborts, summary).failures[0]
    unsafe = judge(drill, {**summary, "max_speed_ratio": 1.2})
    assert not unsafe.passed and "velocity limit" in unsafe.failures[0]


def test_a_joint_spike_holds_at_once_and_resumes():
    run = run_drill(shortened("joint_spike", 2.8))
    r = run.result
    assert r.passed, r.failures
    assert r.measured["joints_implausible_ms"] <= 20
    assert r.measured["safe_hold_ms_after_joints_implausible"] == 0
    assert 500 <= r.measured["resume_ms_after_safe_hold"] <= 800


FAILING = """
defaults:
  set: [robot.twin.camera.width=64, robot.twin.camera.height=64]
drills:
  depth_drop_expects_a_hold:
    about: wrong on purpose - losing depth must not hold the robot
    faults: [depth:cam_high:drop@0.5]
    duration_s: 0.9
    expect: [{kind: safe_hold, within_ms: 200}]
"""


def test_a_failing_drill_exits_1_with_only_json_on_stdout(tmp_path, monkeypatch, capsys):
    configs = tmp_path / "configs"
    shutil.copytree(paths.configs_dir(), configs)
    (configs / "drills.yaml").write_text(FAILING)
    monkeypatch.setenv("STACK_CONFIGS", str(configs))
    monkeypatch.chdir(tmp_path)
    assert main(["drill", "--all", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    (d,) = out["drills"]
    assert set(d) == {"name", "fault", "expected", "measured", "passed"}
    assert d["passed"] is False and d["fault"] == "depth:cam_high:drop@0.5"
    assert d["measured"]["safe_hold_ms"] is None
    assert "no safe_hold event" in d["measured"]["failures"][0]
    (rec,) = (tmp_path / "runs").glob("drills_*/depth_drop_expects_a_hold/summary.json")
    assert json.loads(rec.read_text())["steps"] == 45


def test_unknown_drill_name_at_the_cli_is_one_line_exit_2(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["drill", "no_such_drill"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown drill 'no_such_drill'" in err
    assert "depth_lost_one" in err and not (tmp_path / "runs").exists()
