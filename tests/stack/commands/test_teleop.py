"""`stack teleop` on the emulated ALOHA: the leaders' pose becomes the followers' through the
executor, and the episode is a dataset episode in `stack demos`' format."""

import numpy as np
import pytest

from stack.cli import main

pytest.importorskip("dynamixel_sdk")

from robots.aloha.description import CAMERAS, load_description  # noqa: E402
from robots.aloha.emulator.aloha import EmulatedAloha  # noqa: E402
from robots.aloha.emulator.cameras import PictureCameras  # noqa: E402
from robots.aloha.emulator.physics import ServoPhysics  # noqa: E402
from stack.data.dataset import DatasetInfo, episode_dir  # noqa: E402

D = load_description()


def test_the_followers_go_to_the_leaders_and_the_episode_is_recorded(tmp_path):
    leader = D.home.copy()
    leader[[0, 7]] = [0.3, -0.2]  # the teleoperator turned both waists
    leader[6] = 0.2  # and closed the left gripper most of the way
    native = D.to_native(leader, "real")
    rng = np.random.default_rng(0)

    def frames():  # a camera whose picture changes, as a real one's does; depth 0.4 m
        return {c: (rng.integers(0, 255, (32, 32, 3), dtype=np.uint8),
                    np.full((32, 32), 0.4, np.float32)) for c in CAMERAS}

    cameras = PictureCameras(frames, CAMERAS, depth=True)  # depth cameras, as D405s
    with EmulatedAloha(tmp_path / "dev", ServoPhysics(dt=0.01), leaders=lambda t: native,
                       cameras=cameras, camera_hz=30.0) as emu:
        cfg = emu.write_config(tmp_path / "emu.yaml")
        argv = ["teleop", "--robot", str(cfg), "--task", "fold", "--out", str(tmp_path / "ds"),
                "--seconds", "1.5", "--set", "safety.link.timeout_s=0.5"]
        assert main(argv) == 0
    ep = episode_dir(tmp_path / "ds", 0)
    action, state = np.load(ep / "action.npy"), np.load(ep / "state.npy")
    assert DatasetInfo.read(tmp_path / "ds").cameras == list(CAMERAS)
    assert action.shape[1] == 14 and np.load(ep / "rgb.npy").shape[1:] == (3, 96, 96, 3)
    depth = np.load(ep / "depth.npy")  # millimetres, as `stack demos` writes them
    assert depth.shape[1:] == (3, 96, 96) and np.all(depth[-1, :, 40:56, 40:56] == 400)
    np.testing.assert_allclose(action[-1][[0, 6, 7]], leader[[0, 6, 7]], atol=0.02)
    np.testing.assert_allclose(state[-1][[0, 7]], leader[[0, 7]], atol=0.05)
    steps = np.abs(np.diff(action, axis=0))  # a safe start: no jump toward the leaders
    assert steps[:, :6].max() < D.vmax[0] * 0.02 * 1.01


def _emulated(tmp_path, leaders):
    rng = np.random.default_rng(0)

    def frames():
        return {c: rng.integers(0, 255, (32, 32, 3), dtype=np.uint8) for c in CAMERAS}

    return EmulatedAloha(tmp_path / "dev", ServoPhysics(dt=0.01), leaders=leaders,
                         cameras=PictureCameras(frames, CAMERAS), camera_hz=30.0)


def test_keys_on_a_terminal_start_end_and_throw_away_episodes(tmp_path, monkeypatch, capsys):
    """The operator's keys arrive on a real pseudo-terminal as stdin: space starts episode 1
    and ends it (kept), space starts episode 2, r throws it away, q ends the session."""
    import os
    import pty
    import sys
    import termios
    import threading
    import time

    master, slave = pty.openpty()
    monkeypatch.setattr(sys, "stdin", os.fdopen(slave, "r"))

    def until(ready, timeout=30.0):
        end = time.monotonic() + timeout
        while not ready() and time.monotonic() < end:
            time.sleep(0.05)

    def operator():
        try:
            until(lambda: not termios.tcgetattr(slave)[3] & termios.ICANON)  # teleop listens
            os.write(master, b" ")  # start
            until(lambda: emu.first_command_at is not None)  # the episode has begun to command
            time.sleep(0.5)
            for key, pause in ((b" ", 0.3), (b" ", 1.0), (b"r", 0.3)):
                os.write(master, key)
                time.sleep(pause)
        finally:
            os.write(master, b"q")  # whatever happened above, the session ends

    native = D.to_native(D.home, "real")
    with _emulated(tmp_path, lambda t: native) as emu:
        cfg = emu.write_config(tmp_path / "emu.yaml")
        keys = threading.Thread(target=operator)
        keys.start()
        argv = ["teleop", "--robot", str(cfg), "--task", "fold", "--out", str(tmp_path / "ds"),
                "--episodes", "3", "--seconds", "20", "--start", "key",
                "--set", "safety.link.timeout_s=0.5"]
        assert main(argv) == 0
        keys.join()
    assert termios.tcgetattr(slave)[3] & termios.ICANON  # the terminal is given back as it was
    os.close(master)
    out = capsys.readouterr().out
    assert "operator: end" in out and "operator: discard" in out and "thrown away" in out
    assert "1 teleoperated episodes" in out
    assert (episode_dir(tmp_path / "ds", 0) / "meta.json").exists()
    assert not (episode_dir(tmp_path / "ds", 1) / "meta.json").exists()  # thrown away
    steps = len(np.load(episode_dir(tmp_path / "ds", 0) / "action.npy"))
    assert 5 < steps < 20 * 50  # ended by the key, long before the time limit


def test_squeezing_both_leader_grippers_starts_the_episode(tmp_path, capsys):
    open_, shut = D.home.copy(), D.home.copy()
    shut[[6, 13]] = 0.05
    t0 = []

    def leaders(t):  # the operator squeezes both grippers 0.6 s after the start
        t0.append(t) if not t0 else None
        return D.to_native(shut if t - t0[0] > 0.6 else open_, "real")

    with _emulated(tmp_path, leaders) as emu:
        cfg = emu.write_config(tmp_path / "emu.yaml")
        argv = ["teleop", "--robot", str(cfg), "--task", "fold", "--out", str(tmp_path / "ds"),
                "--seconds", "0.5", "--start", "gripper", "--set", "safety.link.timeout_s=0.5"]
        assert main(argv) == 0
    assert "squeeze both leader grippers" in capsys.readouterr().out
    action = np.load(episode_dir(tmp_path / "ds", 0) / "action.npy")
    assert action[-1][6] < 0.5  # recording began with the grippers shut


def test_start_key_needs_a_terminal(tmp_path, capsys):
    argv = ["teleop", "--robot", "aloha_real", "--task", "fold", "--out", str(tmp_path / "ds"),
            "--start", "key"]
    assert main(argv) == 2
    assert "terminal" in capsys.readouterr().err
