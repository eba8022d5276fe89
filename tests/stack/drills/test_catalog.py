"""The drill catalog (configs/drills.yaml): it loads, covers the issue's faults, and any
malformed entry or unknown name is one clear UserError that names it."""

import textwrap

import pytest

from stack.drills.catalog import load_catalog, select
from stack.errors import UserError
from stack.faults.grammar import parse_fault


def test_the_shipped_catalog_covers_every_fault_boundary():
    cat = load_catalog()
    assert len(cat) >= 12
    specs = [parse_fault(f) for p in cat.values() for f in p.drill.faults]
    kinds = {(f.domain, f.kind) for f in specs}
    assert {("depth", "drop"), ("depth", "holes"), ("depth", "nan"), ("depth", "range"),
            ("depth", "flicker"), ("rgb", "freeze"), ("rgb", "drop"), ("rgb", "delay"),
            ("policy", "stall"), ("policy", "slow"), ("policy", "nan"), ("link", "drop"),
            ("joints", "spike")} <= kinds
    assert any(p.drill.faults[0].startswith("depth:*") for p in cat.values())
    assert any(len(p.drill.faults) > 1 for p in cat.values())
    assert any(p.drill.outcome == "aborts" for p in cat.values())
    for p in cat.values():
        assert p.drill.expect or p.drill.forbid, p.name
        assert p.duration_s > p.drill.fault_start, p.name
        assert p.drill.about, p.name


def test_depth_drills_bound_z_mod_off_at_100_ms_and_rgb_holds_within_a_period():
    cat = load_catalog()
    for p in cat.values():
        if p.drill.faults[0].startswith("depth:"):
            off = [r for r in p.drill.expect if r.kind == "z_mod_off"]
            assert off and off[0].within_s <= 0.1, p.name
            if len(p.drill.faults) == 1:  # depth alone never holds the robot
                assert "safe_hold" in p.drill.forbid, p.name
        if any(f.startswith("rgb:") for f in p.drill.faults):
            hold = [r for r in p.drill.expect if r.kind == "safe_hold"]
            assert hold and hold[0].after.startswith("rgb_") and hold[0].within_s <= 0.02


def test_unknown_names_list_the_catalog():
    cat = load_catalog()
    with pytest.raises(UserError, match="unknown drill 'nope'.*depth_lost_one"):
        select(cat, ["depth_lost_one", "nope"], False)
    with pytest.raises(UserError, match="--all"):
        select(cat, [], False)
    with pytest.raises(UserError, match="not both"):
        select(cat, ["depth_lost_one"], True)
    assert [p.name for p in select(cat, ["link_lost", "link_lost"], False)] == ["link_lost"]
    assert len(select(cat, [], True)) == len(cat)


GOOD = """
drills:
  d:
    faults: [depth:cam_high:drop@1]
    expect: [{kind: z_mod_off, within_ms: 100}]
"""
BAD = [
    ("drills:\n  d:\n    faults: [depth:cam_high:zap@1]\n    forbid: [safe_hold]\n",
     "drill 'd'.*unknown depth fault 'zap'"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n    forbid: [safe_holt]\n",
     "drill 'd'.*unknown event kind 'safe_holt'"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n    expext: []\n", "unknown key 'expext'"),
    ("drills:\n  d:\n    faults: []\n    forbid: [abort]\n", "has no faults"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n", "expects nothing"),
    ("drills: {}\n", "empty"),
    ("drills:\n  Bad-Name:\n    faults: [link:drop@1]\n    forbid: [abort]\n", "rename it"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n"
     "    expect: [{kind: resume, since: end, within_ms: 900}]\n", "never ends"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n"
     "    expect: [{kind: abort, fault: 1, within_ms: 900}]\n", "fault 1 does not exist"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n    duration_s: 2\n"
     "    expect: [{kind: abort, within_ms: 5500}]\n", "raise duration_s"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n"
     "    expect: [{kind: abort, within_ms: 500, not_before_ms: 600}]\n", "not_before_ms"),
    ("drills:\n  d:\n    faults: [link:drop@1]\n    outcome: crashes\n    forbid: [abort]\n",
     "must be one of continues, aborts"),
    ("drills: [a, b\n", "not valid YAML"),
]


def test_a_well_formed_catalog_file_loads(tmp_path):
    path = tmp_path / "drills.yaml"
    path.write_text(textwrap.dedent(GOOD))
    (plan,) = load_catalog(path).values()
    assert plan.policy == "scripted" and plan.task == "pick_vegetables"
    assert plan.drill.fault_start == 1.0 and plan.drill.expect[0].within_s == pytest.approx(0.1)


@pytest.mark.parametrize(("text", "message"), BAD, ids=[m for _, m in BAD])
def test_a_malformed_catalog_is_one_clear_line(tmp_path, text, message):
    path = tmp_path / "drills.yaml"
    path.write_text(text)
    with pytest.raises(UserError, match=message) as e:
        load_catalog(path)
    assert "\n" not in str(e.value)
