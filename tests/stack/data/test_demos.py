"""`stack demos`: the dataset format on a short scripted episode; resume skips done seeds."""

import json

import numpy as np
import pytest

from stack.cli import main
from stack.data.dataset import DatasetInfo, complete_episodes, load_episode
from stack.recorder.provenance import code_revision

FAST = [
    "--set",
    "task.episode_s=0.3",
    "--set",
    "robot.twin.camera.width=64",
    "--set",
    "robot.twin.camera.height=64",
]


def test_demos_write_a_loadable_dataset_and_resume(tmp_path, capsys):
    out = tmp_path / "demos"
    argv = [
        "demos",
        "--task",
        "pick_vegetables",
        "--episodes",
        "1",
        "--seed",
        "7",
        "--out",
        str(out),
        "--image-size",
        "32",
        "--stride",
        "3",
        "--workers",
        "1",
        "--keep-failed",
        *FAST,
    ]
    assert main(argv) == 0
    info = DatasetInfo.read(out)
    assert (info.task, info.image_size, info.stride, info.depth_noise) == (
        "pick_vegetables",
        32,
        3,
        "pseudo",
    )
    (ep,) = complete_episodes(out)
    data = load_episode(ep)
    steps = 15  # 0.3 s at 50 Hz
    assert data["action"].shape == (steps, 14) and data["target"].shape == (steps, 14)
    assert list(data["frame_step"]) == [0, 3, 6, 9, 12]
    assert data["rgb"].shape == (5, 3, 32, 32, 3) and data["rgb"].dtype == np.uint8
    assert data["depth"].dtype == np.uint16 and data["depth"].max() > 0
    assert np.all(np.isfinite(data["state"]))
    meta = json.loads((ep / "meta.json").read_text())
    assert meta["seed"] == 7 and meta["code_revision"] == code_revision()  # what made it
    # demonstrations vary the scene by default (the training set); each episode says how
    assert info.scene_set == "train" and meta["scene"]["set"] == "train"
    assert {"lights", "table", "cameras"} <= set(meta["scene"])
    capsys.readouterr()
    assert main(argv) == 0  # resumes: nothing new to do
    assert "1 already there, 0 new" in capsys.readouterr().out


def test_demos_refuse_a_different_dataset_folder(tmp_path, capsys):
    out = tmp_path / "demos"
    base = [
        "demos",
        "--task",
        "pick_vegetables",
        "--episodes",
        "1",
        "--out",
        str(out),
        "--workers",
        "1",
        "--keep-failed",
        *FAST,
    ]
    assert main([*base, "--image-size", "32"]) == 0
    capsys.readouterr()
    assert main([*base, "--image-size", "48"]) == 2
    assert "different dataset" in capsys.readouterr().err
    # the same settings in another twin scene (a heavier cucumber) are refused too
    scene = DatasetInfo.read(out).scene
    assert len(scene) == 16
    assert main([*base, "--image-size", "32", "--set", "task.twin.cucumber_mass=0.1"]) == 2
    err = capsys.readouterr().err
    assert "another twin scene" in err and scene in err and err.count("\n") == 1
    assert DatasetInfo.read(out).scene == scene  # nothing rewritten
    # the same settings without scene variation: another scene set (and scene) too
    assert main([*base, "--image-size", "32", "--scene", "none"]) == 2
    err = capsys.readouterr().err
    assert "scene_set train, this command none" in err and err.count("\n") == 1


def _demos_argv(out, *extra):
    return ["demos", "--task", "pick_vegetables", "--episodes", "1", "--out", str(out),
            "--image-size", "32", "--workers", "1", *extra, *FAST]


@pytest.mark.parametrize(
    "setting, match",
    [
        ("task.settle_s=.nan", "settle_s"),  # the run config: checked when it loads
        ("robot.twin.depth_noise.params.bogus=1", "twin.depth_noise"),  # when the twin builds
    ],
)
def test_demos_refused_write_nothing(setting, match, tmp_path, capsys):
    out = tmp_path / "demos"
    assert main(_demos_argv(out, "--set", setting)) == 2
    err = capsys.readouterr().err
    assert err.startswith("stack: error: ") and err.count("\n") == 1 and match in err
    assert not out.exists()  # no folder, no dataset.json


@pytest.mark.parametrize(
    "content, match",
    [(b"[1]", "is not a JSON object"), (b"\xff\xfe{}", "is not UTF-8 text")],
)
def test_demos_refuse_a_folder_with_a_bad_dataset_json(content, match, tmp_path, capsys):
    out = tmp_path / "demos"
    out.mkdir()
    (out / "dataset.json").write_bytes(content)
    assert main(_demos_argv(out)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err and "stack demos" in err
    assert (out / "dataset.json").read_bytes() == content  # left as it was
    assert [p.name for p in out.iterdir()] == ["dataset.json"]


def test_perturbed_demos_push_the_arms_and_keep_the_experts_clean_targets(tmp_path):
    def demos(out, *extra):
        argv = ["demos", "--task", "fold", "--episodes", "1", "--seed", "3", "--out", str(out),
                "--image-size", "32", "--workers", "1", "--keep-failed", *extra, *FAST]
        assert main(argv) == 0
        return load_episode(complete_episodes(out)[0])

    clean = demos(tmp_path / "clean")
    pushed = demos(tmp_path / "pushed", "--perturb", "0.1")
    assert DatasetInfo.read(tmp_path / "pushed").perturb == 0.1
    np.testing.assert_array_equal(pushed["target"], clean["target"])  # labels: the expert's
    drift = np.abs(pushed["state"] - clean["state"]).max(axis=0)
    assert drift[[0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12]].max() > 1e-3  # the arms moved off
    assert drift[[6, 13]].max() < 1e-3  # grippers untouched


def test_smooth_offset_starts_at_zero_is_smooth_seeded_and_spares_the_grippers():
    from stack.data.perturb import SmoothOffset

    off = SmoothOffset(0.05, seed=1, period_s=0.5)
    ts = np.arange(0.0, 20.0, 0.002)
    x = np.stack([off(t) for t in ts])
    assert np.all(x[0] == 0) and np.all(x[:, [6, 13]] == 0)
    assert 0.03 < x[:, :6].std() < 0.07
    v = np.diff(x, axis=0) / 0.002
    assert np.abs(np.diff(v, axis=0)).max() < 0.05  # no velocity jump (C1)
    np.testing.assert_array_equal(SmoothOffset(0.05, seed=1, period_s=0.5)(7.3), off(7.3))
    assert not np.array_equal(SmoothOffset(0.05, seed=2, period_s=0.5)(7.3), off(7.3))


def test_runs_and_evaluations_start_off_the_demonstration_seeds():
    """Default seeds: demonstrations from 0, runs and evaluations from 10000, so a policy
    trained on default demonstrations is not run on its own training seeds by default."""
    from stack.cli import build_parser

    parse = build_parser().parse_args
    assert parse(["demos", "--task", "fold", "--episodes", "5", "--out", "d"]).seed == 0
    assert parse(["run", "--robot", "aloha_twin", "--task", "fold"]).seed == 10000
    assert parse(["eval", "--task", "fold"]).seed == 10000


def test_demos_vary_the_scene_by_default_runs_and_evaluations_do_not():
    """Demonstrations draw from the training set; runs and evaluations keep the robot
    config's scene (none) unless told, so the shipped checkpoint's figures stay as they were."""
    from stack.cli import build_parser

    parse = build_parser().parse_args
    assert parse(["demos", "--task", "fold", "--episodes", "5", "--out", "d"]).scene == "train"
    assert parse(["run", "--robot", "aloha_twin", "--task", "fold"]).scene is None
    assert parse(["eval", "--task", "fold", "--scene", "eval"]).scene == "eval"


def test_a_seed_that_failed_at_this_commit_is_not_run_again(tmp_path, capsys, monkeypatch):
    """The same seed at the same commit and config gives the same episode: a resumed
    `stack demos` skips the seeds that failed before (their record says why); another
    commit, or another config, retries."""
    import stack.commands.demos as demos

    out = tmp_path / "demos"
    argv = ["demos", "--task", "pick_vegetables", "--episodes", "1", "--seed", "7",
            "--out", str(out), "--image-size", "32", "--workers", "1", *FAST]
    monkeypatch.setattr(demos, "code_revision", lambda: "a1b2c3")
    assert main(argv) == 0  # 0.3 s: the expert has not picked anything yet
    assert "0 new, 1 failed and skipped" in capsys.readouterr().out
    record = json.loads((out / "failed" / "s000007.json").read_text())
    assert record["code_revision"] == "a1b2c3" and record["seed"] == 7
    assert record["score"] < 100 and "subgoals" in record and not complete_episodes(out)
    assert main(argv) == 0
    assert "1 seeds skipped: they failed before at this commit" in capsys.readouterr().out
    assert main([*argv, "--keep-failed"]) == 0  # failed episodes wanted: it runs, and is kept
    assert "1 failed and kept" in capsys.readouterr().out and len(complete_episodes(out)) == 1
    (complete_episodes(out)[0] / "meta.json").unlink()  # back to none kept
    longer = [a if a != "task.episode_s=0.3" else "task.episode_s=0.32" for a in argv]
    assert main(longer) == 0  # another config: it may not fail the same way
    assert "skipped: they failed before" not in capsys.readouterr().out
    monkeypatch.setattr(demos, "code_revision", lambda: "d4e5f6")  # the expert changed
    assert main(argv) == 0
    said = capsys.readouterr().out
    assert "1 failed and skipped" in said and "skipped: they failed before" not in said
    monkeypatch.setattr(demos, "code_revision", lambda: "d4e5f6+dirty")  # not reproducible
    assert main(argv) == 0 and "skipped: they failed before" not in capsys.readouterr().out
