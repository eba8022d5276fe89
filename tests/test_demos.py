"""`stack demos`: the dataset format on a short scripted episode; resume skips done seeds."""

import json

import numpy as np

from stack.cli import main
from stack.dataset import DatasetInfo, complete_episodes, load_episode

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
    assert json.loads((ep / "meta.json").read_text())["seed"] == 7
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
