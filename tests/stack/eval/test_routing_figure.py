"""Expert usage from recordings: a tiny random CoRE-VLA, two short episodes, one figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stack.cli import main
from stack.eval import routing

FAST = ["--set", "robot.twin.camera.width=64", "--set", "robot.twin.camera.height=64"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """Two 0.8 s fold episodes of core_tiny (random init), depth lost at 0.4 s."""
    out = tmp_path_factory.mktemp("routing") / "runs"
    argv = ["run", "--robot", "aloha_twin", "--task", "fold", "--policy", "core_tiny",
            "--episodes", "2", "--seed", "5", "--out", str(out), "--fault",
            "depth:*:drop@0.4", "--set", "task.episode_s=0.8", *FAST]
    assert main(argv) == 0
    return out


def test_usage_counts_every_step_and_draw_of_every_chunk(runs):
    eps = [routing.read_episode(d) for d in routing.episode_dirs([str(runs)])]
    assert len(eps) == 2 and all(e is not None for e in eps)
    e = eps[0]
    assert (e.n_general, e.n_modality, e.layers, e.task) == (4, 2, [1, 3], "fold")
    assert e.prompt and e.subgoals == ["grasp_lift", "fold"]
    # core_tiny: K = 4 Euler steps x 1 draw x k = 13 tokens per layer and chunk
    assert e.counts.shape[1:] == (2, 6) and np.all(e.counts.sum(axis=2) == 4 * 13)
    assert set(e.z_mod) == {0, 1}  # depth on, then lost
    z0 = np.array(e.z_mod) == 0
    assert e.counts[z0][:, :, 4:].sum() == 0  # no modality expert without depth
    u = routing.usage(eps)
    assert u["dispatches"] == sum(int(x.counts.sum()) for x in eps)
    assert set(u["by_z_mod"]) == {"z_mod = 0", "z_mod = 1"}
    assert u["by_z_mod"]["z_mod = 0"]["usage"][4:] == [0.0, 0.0]
    for kind in ("task", "subgoal", "z_mod"):
        groups = u[f"by_{kind}"].values()
        assert sum(g["dispatches"] for g in groups) == u["dispatches"]
        for g in groups:
            assert sum(g["usage"]) == pytest.approx(1.0)


def test_review_routing_draws_the_png(runs, tmp_path, capsys):
    out = tmp_path / "docs" / "routing.png"
    assert main(["review", "--routing", str(runs), "--out", str(out), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["episodes"] == 2 and got["figure"] == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_routing_input_is_one_line(runs, tmp_path, capsys):
    assert main(["review", "--routing", str(tmp_path / "none")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["review", "--routing", str(runs), "--out", str(tmp_path / "x.jpg")]) == 2
    assert "PNG" in capsys.readouterr().err


def test_subgoal_phase_follows_the_rubric():
    e = routing.EpisodeRouting(Path("."), "fold_clothes", "", 4, 2, [1], [0, 10, 20, 30],
                               [1, 1, 0, 1], np.ones((4, 1, 6), np.int64),
                               ["left_sleeve", "right_sleeve", "fold_1", "fold_2"],
                               {"left_sleeve": 5, "right_sleeve": 15, "fold_1": 25,
                                "fold_2": 30})
    assert [e.phase(s) for s in e.steps] == ["left_sleeve", "right_sleeve", "fold_1",
                                             routing.ALL_DONE]
    other = routing.EpisodeRouting(Path("."), "pick_vegetables", "pick", 4, 2, [1], [0],
                                   [0], np.full((1, 1, 6), 2, np.int64), ["grasp_cucumber"])
    u = routing.usage([e, other])
    assert list(u["by_subgoal"])[:2] == ["fold_clothes: left_sleeve",
                                         "fold_clothes: right_sleeve"]
    assert set(u["by_task"]) == {"fold_clothes", "pick_vegetables: pick"}
    with pytest.raises(routing.UserError, match="different experts"):
        routing.usage([e, routing.EpisodeRouting(Path("."), "x", "", 8, 4, [1], [], [],
                                                 np.zeros((0, 1, 12), np.int64))])
