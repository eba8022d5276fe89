"""`stack run` over the emulated ALOHA (servo physics, pictures for cameras): summary.json
tells an episode's time as a twin episode's does, from 0 at its first step."""

import json

import numpy as np
import pytest

from stack.cli import main

pytest.importorskip("dynamixel_sdk")

from robots.aloha.description import CAMERAS, load_description  # noqa: E402
from robots.aloha.emulator.aloha import EmulatedAloha  # noqa: E402
from robots.aloha.emulator.cameras import PictureCameras  # noqa: E402
from robots.aloha.emulator.physics import ServoPhysics  # noqa: E402

D = load_description()
# one arm as the twin's sagged after 10 s of re-aiming its actuators at where it was
DROOPED = [0.003, -1.067, 1.578, 0.071, 0.377, -0.09, 0.175]


def test_safety_events_carry_the_episodes_time_not_the_monotonic_clock(tmp_path):
    rng = np.random.default_rng(0)

    def frames():
        return {c: rng.integers(0, 255, (32, 32, 3), dtype=np.uint8) for c in CAMERAS}

    # the arms drooping toward the table (the executor's collision_margin at its step 0,
    # on its own clock), then the left bus unplugged for a while (link_lost, the robot's)
    physics = ServoPhysics(dt=0.01)
    physics.q = D.to_native(np.array(DROOPED * 2), "real")
    with EmulatedAloha(tmp_path / "dev", physics,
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
    assert {"link_lost", "collision_margin"} <= kinds, s["safety_events"]
    for e in s["safety_events"]:  # the monotonic clock read thousands of seconds here
        assert 0.0 <= e["t"] <= s["wall_time_s"], e
