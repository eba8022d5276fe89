"""One contract, two backends: the twin, and the real backend on a fake device.

Each harness gives the same verbs: make a connected robot, let time pass, and say what the
hardware was last told (in that backend's native units).
"""

import time

import numpy as np
import pytest

from robots.aloha.config import CameraConfig, RealConfig, RobotConfig, TwinConfig
from robots.aloha.description import GRIPPER_INDEX, load_description
from robots.aloha.real_backend import RealBackend
from robots.aloha.twin_backend import TwinBackend
from tests.robots.fake_driver import FakeDriver

D = load_description()
GI = list(GRIPPER_INDEX)


class TwinHarness:
    native = "twin"

    def make(self):
        cfg = RobotConfig(
            backend="twin",
            twin=TwinConfig(camera=CameraConfig(width=32, height=24, rate_hz=25.0)),
        )
        self.robot = TwinBackend(cfg, task="pick_vegetables", seed=3)
        self.robot.connect()
        return self.robot

    def wait(self, seconds):
        for _ in range(round(seconds / 0.02)):
            self.robot.advance(0.02)

    def sent_native(self):
        return self.robot.world.targets14()


class RealHarness:
    native = "real"

    def make(self):
        self.driver = FakeDriver()
        cfg = RobotConfig(backend="real", real=RealConfig(reply_timeout_s=0.5))
        self.robot = RealBackend(cfg, driver=self.driver)
        self.robot.connect()
        return self.robot

    def wait(self, seconds):
        time.sleep(seconds * 0.05)  # the fake's servos are there at once; stamps must move

    def sent_native(self):
        return self.driver.written[-1]


@pytest.fixture(params=[TwinHarness, RealHarness], ids=["twin", "real"])
def rig(request):
    h = request.param()
    robot = h.make()
    yield h, robot
    robot.close()


def test_read_shapes_dtypes_and_units(rig):
    _, robot = rig
    obs = robot.read()
    assert obs.qpos.shape == (14,) and obs.qpos.dtype == np.float64
    assert obs.qvel.shape == (14,) and obs.qvel.dtype == np.float64
    assert np.all(np.isfinite(obs.qpos)) and np.isfinite(obs.stamp)
    assert set(obs.cams) == set(D.cameras)
    for frame in obs.cams.values():
        assert frame.rgb is not None and frame.rgb.dtype == np.uint8
        assert frame.rgb.ndim == 3 and frame.rgb.shape[2] == 3
        assert frame.depth is not None and frame.depth.dtype == np.float32
        assert frame.depth.shape == frame.rgb.shape[:2]
        assert np.isfinite(frame.rgb_stamp) and frame.rgb_stamp <= robot.now() + 1e-9
    assert np.all((obs.qpos[GI] >= 0.0) & (obs.qpos[GI] <= 1.0))
    np.testing.assert_allclose(obs.qpos, D.home, atol=0.02)  # both start at home
    pin = obs.policy_input("fold", with_depth=True)
    assert pin["state"].dtype == np.float32 and set(pin["images"]) == set(D.cameras)


def test_stamps_are_monotonic(rig):
    h, robot = rig
    stamps, cam_stamps = [], []
    for _ in range(4):
        obs = robot.read()
        stamps.append(obs.stamp)
        cam_stamps.append(obs.cams["cam_high"].rgb_stamp)
        h.wait(0.06)
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    assert all(b >= a for a, b in zip(cam_stamps, cam_stamps[1:], strict=False))
    assert cam_stamps[-1] > cam_stamps[0]  # new frames arrive
    assert robot.now() >= stamps[-1]


def test_command_reaches_its_target(rig):
    h, robot = rig
    target = D.home.copy()
    target[[0, 1, 2, 8, 11]] += [0.05, 0.04, -0.05, -0.05, 0.06]
    target[GI] = [0.5, 0.25]
    robot.command(target)
    np.testing.assert_allclose(h.sent_native(), D.to_native(target, h.native), atol=1e-12)
    h.wait(1.0)
    obs = robot.read()
    np.testing.assert_allclose(obs.qpos[list(D.arm_index)], target[list(D.arm_index)], atol=0.02)
    np.testing.assert_allclose(obs.qpos[GI], target[GI], atol=0.05)


def test_out_of_range_commands_are_clipped(rig):
    h, robot = rig
    obs = robot.read()
    target = obs.qpos.copy()
    target[1] = D.hi[1] + 5.0  # far beyond the shoulder's upper limit
    target[6], target[13] = 1.7, -0.4  # grippers beyond open / closed
    robot.command(target)
    sent = D.from_native(h.sent_native(), h.native)
    assert sent[1] <= D.hi[1] + 1e-12
    assert np.all(sent >= D.lo - 1e-12) and np.all(sent <= D.hi + 1e-12)
    assert sent[6] == pytest.approx(1.0) and sent[13] == pytest.approx(0.0)


def test_bad_commands_are_rejected_and_nothing_is_sent(rig):
    h, robot = rig
    robot.command(D.home)
    before = np.array(h.sent_native())
    q = D.home.copy()
    q[4] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        robot.command(q)
    with pytest.raises(ValueError, match="14"):
        robot.command(np.zeros(7))
    np.testing.assert_array_equal(h.sent_native(), before)


def test_hold_keeps_the_arms_where_they_are_and_the_grip(rig):
    h, robot = rig
    target = D.home.copy()
    target[GI] = [0.2, 0.3]
    robot.command(target)
    h.wait(0.2)
    robot.hold()
    held = D.from_native(h.sent_native(), h.native)
    measured = robot.read().qpos
    arm = list(D.arm_index)
    np.testing.assert_allclose(held[arm], measured[arm], atol=1e-3)
    np.testing.assert_allclose(held[GI], [0.2, 0.3], atol=1e-9)  # the grip target, not the fingers


def test_link_health_and_close_is_idempotent(rig):
    _, robot = rig
    link = robot.link()
    assert link.connected and link.last_reply_age_s < 0.5
    robot.close()
    robot.close()
    assert not robot.link().connected
