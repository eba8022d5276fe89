"""`stack results`: the spec's checks, the paired statistics against known values, the
table's arithmetic, and one small table run, refused, resumed and written."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml

from stack.cli import main
from stack.errors import UserError
from stack.eval import spec as spec_mod
from stack.eval.report import report
from stack.eval.results import markdown, paired
from stack.eval.stats import mcnemar_exact, paired_difference, t975, wilson_interval

SHORT = ["task.episode_s=0.5", "robot.twin.camera.width=64", "robot.twin.camera.height=64"]


def test_exact_mcnemar_is_the_two_sided_binomial():
    # scipy.stats.binomtest(min, a + b, 0.5).pvalue, and R's binom.test, give these
    assert mcnemar_exact(0, 5) == pytest.approx(0.0625)
    assert mcnemar_exact(1, 9) == pytest.approx(0.021484375)
    assert mcnemar_exact(9, 1) == mcnemar_exact(1, 9)  # two-sided
    assert mcnemar_exact(2, 12) == pytest.approx(0.012939453125)
    assert mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(0, 1) == 1.0
    assert mcnemar_exact(0, 0) == 1.0  # no discordant pair: nothing against "no difference"
    with pytest.raises(ValueError):
        mcnemar_exact(-1, 2)


def test_paired_difference_is_the_t_interval_of_the_differences():
    diff, (lo, hi) = paired_difference([100.0, 50.0, 75.0], [50.0, 50.0, 25.0])
    half = 4.303 * math.sqrt(((50 - 100 / 3) ** 2 * 2 + (100 / 3) ** 2) / 2) / math.sqrt(3)
    assert diff == pytest.approx(100 / 3)
    assert (lo, hi) == pytest.approx((100 / 3 - half, 100 / 3 + half))
    assert half == pytest.approx(71.71, abs=0.01)  # scipy: t.ppf(0.975, 2) * s / sqrt(3)
    assert t975(39) == pytest.approx(2.0227, abs=1e-3)  # at the table's n = 40
    with pytest.raises(ValueError):
        paired_difference([1.0], [1.0, 2.0])


def _write_spec(path: Path, **changes) -> Path:
    doc = {
        "title": "smoke",
        "seed": 70000,
        "episodes": 2,
        "min_rollouts": 1,
        "overrides": SHORT,
        "tasks": [{"id": "veg", "task": "pick_vegetables", "label": "Vegetables"}],
        "rows": [
            {"id": "nodepth", "label": "no depth", "policy": "core_tiny", "depth": False},
            {"id": "drop", "label": "depth lost", "policy": "core_tiny", "depth": True,
             "depth_model": "camera", "faults": ["depth:*:drop@0.2"]},
            {"id": "truth", "label": "true depth", "policy": "core_tiny", "depth": True,
             "depth_model": "truth"},
        ],
        "comparisons": [{"name": "with vs without", "a": "truth", "b": "nodepth"}],
        "modality": {"core": {"with_depth": "truth", "without_depth": "nodepth"},
                     "curve": ["nodepth", "drop", "truth"]},
        "paper": {"note": "real robot, 20 rollouts", "rows": {"truth": {"veg": [78.8, 70]}}},
    }
    doc.update(changes)
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("change, message", [
    ({"comparisons": [{"name": "c", "a": "truth", "b": "dense"}]},
     "comparison 'c': no row 'dense' in rows"),
    ({"rows": [{"id": "x", "label": "x", "policy": "core_tiny", "depth": True}]},
     "row x: depth: true needs depth_model"),
    ({"rows": [{"id": "x", "label": "x", "policy": "core_tiny", "depth": False,
                "faults": ["depth:*:drop@1.0"]}]}, "a depth fault with depth: false"),
    ({"rows": [{"id": "Bad-id", "label": "x", "policy": "core_tiny", "depth": False}]},
     "row id 'Bad-id' must be lower-case"),
    ({"rows": [{"id": "x", "label": "x", "policy": "core_tiny", "depth": True,
                "depth_model": "lidar"}]}, "must be one of pseudo, camera, truth"),
    ({"tasks": [{"id": "veg", "task": "pick_vegetables", "label": "a"},
                {"id": "veg", "task": "fold", "label": "b"}]}, "task id 'veg' is given twice"),
    ({"paper": {"note": "n", "rows": {"truth": {"clothes": [1, 2]}}}},
     "paper.rows.truth: no task 'clothes'"),
    ({"episodes": 0}, "episodes and min_rollouts must be at least 1"),
    ({"seeds": 3}, "unknown key 'seeds'"),
])
def test_a_bad_spec_is_one_line_naming_the_key(tmp_path, change, message):
    path = _write_spec(tmp_path / "spec.yaml", **change)
    with pytest.raises(UserError) as e:
        spec_mod.load(path)
    assert message in str(e.value) and str(path) in str(e.value)
    assert "\n" not in str(e.value)


def test_the_shipped_paper_spec_loads_and_asks_40_fresh_rollouts_per_cell():
    spec = spec_mod.load(Path("configs/results/paper_table.yaml"))
    assert spec.min_rollouts == 40
    assert {t.task for t in spec.tasks} == {"fold_clothes", "pick_vegetables", "fold"}
    for task in spec.tasks:
        per_cell = spec.episodes_of(task) * (10 if task.fabrics == "eval" else 1)
        assert per_cell >= 40 and spec.seeds(task)[0] == spec.seed
    assert spec.seed >= 70000  # not the seeds any earlier evaluation or choice looked at
    assert spec.modality is not None and spec.modality.naive is not None


def _row(seed, success, score, fabric=None):
    return {"seed": seed, "fabric": fabric, "success": success, "score": score,
            "subgoals": {"a": score >= 50, "b": success}, "limit_violations": 0,
            "depth_available_fraction": 1.0}


def _report(rows, planned):
    settings = {"task": "pick_vegetables", "robot": "aloha_twin", "policy": "p",
                "policy_note": "", "depth": "on", "faults": [], "overrides": [],
                "seeds": [0, planned - 1], "episodes_planned": planned, "fabrics": None}
    return report(settings, rows, 1.0)


def test_the_table_pairs_rows_seed_by_seed(tmp_path):
    spec = spec_mod.load(_write_spec(tmp_path / "spec.yaml", episodes=6))
    # truth succeeds on seeds 0-4, nodepth on 0-1 and 5: 3 pairs truth-only, 1 nodepth-only
    truth = _report([_row(s, s < 5, 100.0 if s < 5 else 50.0) for s in range(6)], 6)
    nodepth = _report([_row(s, s in (0, 1, 5), 100.0 if s in (0, 1, 5) else 0.0)
                       for s in range(6)] + [{"seed": 6, "error": "boom", "success": False,
                                              "score": None, "subgoals": {}}], 7)
    p = paired(truth, nodepth)
    assert (p["pairs"], p["a_only"], p["b_only"]) == (6, 3, 1)  # the error row is no pair
    assert p["p"] == pytest.approx(mcnemar_exact(3, 1)) and p["p"] == pytest.approx(0.625)
    assert p["score_diff"] == pytest.approx((0 + 0 + 100 + 100 + 100 - 50) / 6)
    reports = {("veg", "truth"): truth, ("veg", "nodepth"): nodepth, ("veg", "drop"): None}
    text = markdown(spec, reports, command="stack results ...", plot="x.png")
    lo, hi = wilson_interval(5, 6)
    assert "| true depth | 6 | 91.7 " in text and f"83 ({100 * lo:.0f}-{100 * hi:.0f})" in text
    assert "| no depth | 6 (+1 errors) |" in text and "| depth lost | 0 | - | - |" in text
    assert "78.8 / 70" in text and "real robot, 20 rollouts" in text  # the paper beside ours
    assert "| with vs without | truth | nodepth | 6 | +41.7 " in text
    assert "| 5 / 3 | 3 / 1 | 0.625 |" in text
    assert "unfinished" in text and "Fewer than 40 rollouts" in text
    # the appendix: a line per seed, a column per row (nodepth, drop, truth)
    assert "| 6 | err | . | . |" in text and "| 0 | 2/2, 100 | . | 2/2, 100 |" in text
    assert "![score against the share of frames with depth](x.png)" in text
    assert "mostly ran without it" not in text
    assert "| truth | 6/6 | 5/6 |" in text and "| drop | - | - |" in text  # subgoals a, b
    # a with-depth row whose depth the monitor refused is said, not passed off as with depth
    blind = _report([{**r, "depth_available_fraction": 0.0} for r in truth["per_episode"]], 6)
    text = markdown(spec, {**reports, ("veg", "truth"): blind}, command="c", plot=None)
    assert "mostly ran without it: truth (0%)" in text


def test_ground_truth_depth_is_the_renderers_within_the_cameras_range():
    truth = spec_mod.Row("t", "t", "core_tiny", True, "truth").set_overrides()
    assert truth[0] == "robot.twin.depth_noise.model=camera"  # its range, none of its noise
    assert "robot.twin.depth_noise.params.axial_noise=0.0" in truth
    assert spec_mod.Row("c", "c", "p", True, "camera", overrides=["a=1"]).set_overrides() == [
        "robot.twin.depth_noise.model=camera", "a=1"]


def test_a_small_table_runs_refuses_a_rerun_and_resumes(tmp_path, capsys):
    """Three rows on two seeds (two of them a random-weight checkpoint), in this process;
    then two lost rollouts come back with --resume on two workers, the others untouched;
    a changed spec, or the checkpoint trained on at the same path, is refused."""
    import torch

    import policy

    model = policy.load("core_tiny").model
    ck = policy.save_checkpoint(model, tmp_path / "ck")
    rows = [
        {"id": "nodepth", "label": "no depth", "policy": str(ck), "depth": False},
        {"id": "drop", "label": "depth lost", "policy": "core_tiny", "depth": True,
         "depth_model": "camera", "faults": ["depth:*:drop@0.2"]},
        {"id": "truth", "label": "true depth", "policy": str(ck), "depth": True,
         "depth_model": "truth"},
    ]
    spec = _write_spec(tmp_path / "spec.yaml", rows=rows)
    out, table = tmp_path / "out", tmp_path / "docs" / "results.md"
    argv = ["results", "--spec", str(spec), "--out", str(out), "--markdown", str(table),
            "--workers", "1"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "nodepth" in printed and f"table: {table}" in printed
    cells = {rid: json.loads((out / "veg" / rid / "eval.json").read_text())
             for rid in ("nodepth", "drop", "truth")}
    assert all(c["complete"] and [r["seed"] for r in c["per_episode"]] == [70000, 70001]
               for c in cells.values())
    share = {rid: c["per_episode"][0]["depth_available_fraction"] for rid, c in cells.items()}
    assert share["nodepth"] == 0.0 and share["truth"] == 1.0 and 0 < share["drop"] < 1
    assert table.read_text().startswith("# smoke")
    assert (table.parent / "results_depth_share.png").read_bytes()[:4] == b"\x89PNG"

    assert main(argv) == 2  # a second run into the same folder: --resume or another --out
    assert "--resume goes on with it" in capsys.readouterr().err

    # a rollout lost from two cells each (as a kill mid-cell leaves them)
    lost = {rid: json.loads((out / "veg" / rid / "eval.json").read_text())
            for rid in ("nodepth", "drop")}
    for rid, doc in lost.items():
        (out / "veg" / rid / "eval.json").write_text(
            json.dumps({**doc, "per_episode": doc["per_episode"][:1], "complete": False}))
    truth_before = (out / "veg" / "truth" / "eval.json").read_text()
    assert main([*argv[:-1], "2", "--resume"]) == 0  # the two rollouts on two workers
    for rid, doc in lost.items():
        again = json.loads((out / "veg" / rid / "eval.json").read_text())
        assert again["complete"] and again["per_episode"][0] == doc["per_episode"][0]
        # seeded: the same episode whichever process ran it
        assert again["per_episode"][1]["command_digest"] == (
            doc["per_episode"][1]["command_digest"])
    assert json.loads((out / "veg" / "truth" / "eval.json").read_text())["per_episode"] == (
        json.loads(truth_before)["per_episode"])
    capsys.readouterr()

    assert json.loads((out / "veg" / "nodepth" / "eval.json").read_text())["policy_digest"]

    _write_spec(spec, rows=rows, seed=71000)
    assert main([*argv, "--resume"]) == 2
    assert "cell veg/nodepth" in capsys.readouterr().err
    _write_spec(spec, rows=rows)
    with torch.no_grad():
        next(model.parameters()).add_(1.0)  # trained on: other weights at the same path
    policy.save_checkpoint(model, ck)
    assert main([*argv, "--resume"]) == 2
    assert "ran with other settings (policy_digest)" in capsys.readouterr().err


def test_too_few_rollouts_per_cell_is_refused_before_any_episode(tmp_path, capsys):
    spec = _write_spec(tmp_path / "spec.yaml", min_rollouts=40)
    assert main(["results", "--spec", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "cell veg/nodepth has 2 rollouts, fewer than min_rollouts 40" in err
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_a_fabric_task_shows_each_fabric(tmp_path):
    spec = spec_mod.load(_write_spec(
        tmp_path / "spec.yaml", episodes=1,
        tasks=[{"id": "fab", "task": "fold", "label": "Fabrics", "fabrics": "red,cream"}],
        paper=None))
    settings = {"task": "fold", "robot": "aloha_twin", "policy": "p", "policy_note": "",
                "depth": "on", "faults": [], "overrides": [], "seeds": [0, 0],
                "episodes_planned": 2, "fabrics": ["red", "cream"]}
    doc = report(settings, [_row(0, True, 100.0, "red"), _row(0, False, 50.0, "cream")], 1.0)
    text = markdown(spec, {("fab", "truth"): doc, ("fab", "nodepth"): None,
                           ("fab", "drop"): None}, command="c", plot=None)
    assert "| row | red | cream |" in text and "| truth | 100 / 100 | 50 / 0 |" in text
    assert "| nodepth | - | - |" in text
    # the appendix in the selection's order, not the alphabet's
    assert text.index("| 0 | red |") < text.index("| 0 | cream |")
