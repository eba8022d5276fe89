"""`stack bench episode` times the parts of a real episode without changing it."""

import pytest

from stack.bench.episode import SEED, STAGES, measure
from stack.setup import assemble

SHORT = ["task.episode_s=0.6"]


def test_an_instrumented_episode_is_the_same_episode_and_its_stages_add_up():
    m = measure("pick_vegetables", True, policy="scripted", overrides=SHORT)
    ctx = assemble.prepare(robot="aloha_twin", task="pick_vegetables", policy="scripted",
                           faults=[], overrides=SHORT, depth=True, realtime=False)
    plain = assemble.run_one(ctx, SEED, None, record=False, progress_desc=None)
    assert m["summary"]["command_digest"] == plain["command_digest"]

    st = m["stages"]
    assert tuple(st) == STAGES and all(v >= 0 for v in st.values())
    for stage in ("physics", "scorer", "rendering", "monitors", "policy", "executor",
                  "recording"):
        assert st[stage] > 0, stage
    assert sum(st.values()) == pytest.approx(m["wall_s"], rel=0.02)
    assert m["sim_s"] == pytest.approx(0.6)


def test_without_depth_nothing_is_rendered_for_depth_noise():
    m = measure("pick_vegetables", False, policy="scripted", overrides=SHORT, record=False)
    assert m["stages"]["depth_noise"] == 0.0 and m["stages"]["recording"] == 0.0
    assert m["stages"]["rendering"] > 0  # RGB still


def test_a_model_computing_beside_the_loop_changes_nothing_of_the_episode():
    ctx = assemble.prepare(robot="aloha_twin", task="fold", policy="core_tiny", faults=[],
                           overrides=SHORT, depth=True, realtime=False)

    def alone(parts):
        assert parts.infer_beside  # a bare local model does, unless told otherwise
        parts.infer_beside = False

    plain = assemble.run_one(ctx, SEED, None, record=False, progress_desc=None, instrument=alone)
    m = measure("fold", True, policy="core_tiny", overrides=SHORT, record=False)
    assert m["summary"]["command_digest"] == plain["command_digest"]
    assert m["stages"]["policy"] == 0.0 and m["beside"]["policy"] > 0  # not on the loop
