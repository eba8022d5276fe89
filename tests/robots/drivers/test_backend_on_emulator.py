"""The real backend, its Dynamixel driver and the emulated ALOHA, wired as `stack run
--robot <emulate's config>` wires them: stack units in, bytes on ptys, a lost link seen."""

import time

import numpy as np

from robots.aloha.config import RealConfig, RobotConfig
from robots.aloha.description import load_description
from robots.aloha.real_backend import RealBackend
from tests.robots.drivers.conftest import LATENCY_MS

D = load_description()


def backend(emu) -> RealBackend:
    real = emu.robot_config()["real"]
    real["driver_args"]["latency_ms"] = LATENCY_MS
    real["reply_timeout_s"] = 0.3
    robot = RealBackend(RobotConfig(backend="real", cameras=[], real=RealConfig(**real)))
    robot.connect()
    return robot


def test_stack_units_through_the_wire_and_a_link_lost_and_regained(emu):
    robot = backend(emu)
    try:
        obs = robot.read()
        np.testing.assert_allclose(obs.qpos, D.home, atol=2e-3)
        target = obs.qpos.copy()
        target[[0, 6]] = [0.01, 0.5]  # left waist a little, left gripper half open
        t0 = time.monotonic()  # the servos move at their profile speed: wait for them,
        while time.monotonic() - t0 < 3.0:  # however loaded the machine is
            robot.command(target)
            time.sleep(0.02)
            if np.allclose(robot.read().qpos[[0, 6]], [0.01, 0.5], atol=2e-3):
                break
        np.testing.assert_allclose(robot.read().qpos[[0, 6]], [0.01, 0.5], atol=2e-3)
        emu.buses["follower_left"].unplug()
        t0 = time.monotonic()
        while robot.link().connected and time.monotonic() - t0 < 2.0:
            robot.read()
            robot.hold()
        health = robot.link()
        assert not health.connected
        assert "unplugged" in health.detail or "cannot open" in health.detail
        emu.buses["follower_left"].plug()
        for _ in range(5):  # the replug's watchdog report, then readings again
            robot.read()
            robot.hold()
        assert robot.link().connected
    finally:
        robot.close()
