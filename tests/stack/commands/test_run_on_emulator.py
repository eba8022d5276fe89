"""`stack run` over the emulated ALOHA (servo physics, pictures for cameras): summary.json
tells an episode's time as a twin episode's does, from 0 at its first step."""

import json

import numpy as np
import pytest

from stack.cli import main

pytest.importorskip("dynamixel_sdk")

from robots.aloha.description import CAMERAS  # noqa: E402
from robots.aloha.emulator.aloha import EmulatedAloha  # noqa: E402
from robots.aloha.emulator.cameras import PictureCameras  # noqa: E402
from robots.aloha.emulator.physics import ServoPhysics  # noqa: E402


def test_safety_events_carry_the_episodes_time_not_the_monotonic_clock(tmp_path):
    rng = np.random.default_rng(0)

    def frames():
        return {c: rng.integers(0, 255, (32, 32, 3), dtype=np.uint8) for c in CAMERAS}

    # the left bus unplugged for a while: a link_lost event is sure to come
    with EmulatedAloha(tmp_path / "dev", ServoPhysics(dt=0.01),
                       faults=["bus:follower_left:unplug@0.5-0.8"],
                       cameras=PictureCameras(frames, CAMERAS), camera_hz=30.0) as emu:
        cfg = emu.write_config(tmp_path / "emu.yaml")
        argv = ["run", "--robot", str(cfg), "--task", "fold", "--policy", "core_tiny",
                "--no-depth", "--out", str(tmp_path / "runs"), "--set", "task.episode_s=2",
                "--set", "safety.link.timeout_s=0.2", "--set", "safety.rgb.period_s=0.2"]
        assert main(argv) == 0
    (summary,) = tmp_path.glob("runs/*/summary.json")
    s = json.loads(summary.read_text())
    kinds = {e["kind"] for e in s["safety_events"]}
    assert "link_lost" in kinds, s["safety_events"]
    for e in s["safety_events"]:  # the monotonic clock read thousands of seconds here
        assert 0.0 <= e["t"] <= s["wall_time_s"], e
