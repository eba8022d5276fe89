"""`stack teleop` on the emulated ALOHA: the leaders' pose becomes the followers' through the
executor, and the episode is a dataset episode in `stack demos`' format."""

import numpy as np
import pytest

from stack.cli import main

pytest.importorskip("dynamixel_sdk")

from robots.aloha.description import CAMERAS, load_description  # noqa: E402
from robots.aloha.emulator.aloha import EmulatedAloha  # noqa: E402
from robots.aloha.emulator.physics import ServoPhysics  # noqa: E402
from stack.data.dataset import DatasetInfo, episode_dir  # noqa: E402

D = load_description()


def test_the_followers_go_to_the_leaders_and_the_episode_is_recorded(tmp_path):
    leader = D.home.copy()
    leader[[0, 7]] = [0.3, -0.2]  # the teleoperator turned both waists
    leader[6] = 0.2  # and closed the left gripper most of the way
    native = D.to_native(leader, "real")
    rng = np.random.default_rng(0)

    def frames():  # a camera whose picture changes, as a real one's does
        return {c: rng.integers(0, 255, (32, 32, 3), dtype=np.uint8) for c in CAMERAS}

    with EmulatedAloha(tmp_path / "dev", ServoPhysics(dt=0.01), leaders=lambda t: native,
                       cameras=frames, camera_hz=30.0, camera_names=CAMERAS) as emu:
        cfg = emu.write_config(tmp_path / "emu.yaml")
        argv = ["teleop", "--robot", str(cfg), "--task", "fold", "--out", str(tmp_path / "ds"),
                "--seconds", "1.5", "--set", "safety.link.timeout_s=0.5"]
        assert main(argv) == 0
    ep = episode_dir(tmp_path / "ds", 0)
    action, state = np.load(ep / "action.npy"), np.load(ep / "state.npy")
    assert DatasetInfo.read(tmp_path / "ds").cameras == list(CAMERAS)
    assert action.shape[1] == 14 and np.load(ep / "rgb.npy").shape[1:] == (3, 96, 96, 3)
    np.testing.assert_allclose(action[-1][[0, 6, 7]], leader[[0, 6, 7]], atol=0.02)
    np.testing.assert_allclose(state[-1][[0, 7]], leader[[0, 7]], atol=0.05)
    steps = np.abs(np.diff(action, axis=0))  # a safe start: no jump toward the leaders
    assert steps[:, :6].max() < D.vmax[0] * 0.02 * 1.01
