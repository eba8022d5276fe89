"""The real backend's guarantees: clear errors without hardware, never a hang, safe commands."""

import time

import numpy as np
import pytest

from robots.aloha.config import GripperCalibration, RealConfig, RobotConfig
from robots.aloha.description import load_description
from robots.aloha.errors import RobotError
from robots.aloha.real_backend import RealBackend
from stack.setup.robots import load_robot_config
from tests.robots.fake_driver import FakeDriver, SlowOpenDriver

D = load_description()


def real_cfg(**kw) -> RobotConfig:
    return RobotConfig(backend="real", real=RealConfig(**kw))


def test_shipped_config_without_hardware_is_one_clear_line():
    robot = RealBackend(load_robot_config("aloha_real"))
    with pytest.raises(RobotError) as e:
        robot.connect()
    msg = str(e.value)
    assert "no hardware configured" in msg and "aloha_real.yaml" in msg and "\n" not in msg


def test_driver_from_config_path():
    cfg = real_cfg(
        driver="tests.robots.fake_driver:FakeDriver", device="fake0", driver_args={"seed": 4}
    )
    robot = RealBackend(cfg)
    robot.connect()
    assert robot.read().qpos.shape == (14,)
    robot.close()


@pytest.mark.parametrize(
    ("driver", "match"),
    [
        ("no_colon_here", "package.module:ClassName"),
        ("robots_missing_sdk.driver:Arm", "cannot be imported"),
        ("tests.robots.fake_driver:NoSuchDriver", "has no class"),
    ],
)
def test_bad_driver_names_are_one_clear_line(driver, match):
    with pytest.raises(RobotError, match=match):
        RealBackend(real_cfg(driver=driver, device="x")).connect()


def test_a_driver_whose_constructor_fails():
    cfg = real_cfg(
        driver="tests.robots.fake_driver:FakeDriver", device="x", driver_args={"colour": "red"}
    )
    with pytest.raises(RobotError, match="failed to start: TypeError: .*colour"):
        RealBackend(cfg).connect()


def test_device_that_fails_to_open():
    robot = RealBackend(
        real_cfg(device="/dev/ttyDXL"), driver=FakeDriver(open_error="port /dev/ttyDXL busy")
    )
    with pytest.raises(RobotError, match="cannot open /dev/ttyDXL: port /dev/ttyDXL busy"):
        robot.connect()


def test_device_that_never_opens_times_out():
    robot = RealBackend(real_cfg(device="arm0", open_timeout_s=0.1), driver=SlowOpenDriver())
    t0 = time.monotonic()
    with pytest.raises(RobotError, match="did not open within 0.1 s"):
        robot.connect()
    assert time.monotonic() - t0 < 0.5


def test_a_silent_driver_is_a_lost_link_never_a_hang():
    fake = FakeDriver()
    robot = RealBackend(real_cfg(reply_timeout_s=0.02, link_timeout_s=0.08), driver=fake)
    robot.connect()
    first = robot.read()
    fake.hang()
    t0 = time.monotonic()
    for _ in range(5):
        obs = robot.read()
        robot.command(first.qpos)
    elapsed = time.monotonic() - t0
    assert elapsed < 0.5  # 5 reads + 5 commands, each bounded by reply_timeout_s
    assert obs.stamp == first.stamp  # the last reading, ageing
    for c, f in obs.cams.items():  # no new frames: the last ones, their stamps ageing
        assert f.rgb is not None and f.rgb_stamp == first.cams[c].rgb_stamp
    time.sleep(0.1)
    link = robot.link()
    assert not link.connected and link.last_reply_age_s > 0.08
    assert "no reply" in link.detail
    assert robot.missed_replies >= 5
    fake.resume()
    time.sleep(0.05)
    later = robot.read()
    assert later.stamp > first.stamp and robot.link().connected
    robot.close()


def test_driver_errors_are_missed_replies_with_the_reason():
    fake = FakeDriver()
    robot = RealBackend(real_cfg(link_timeout_s=0.05), driver=fake)
    robot.connect()
    fake.fail_next = "servo 4 overload"
    robot.read()
    time.sleep(0.06)
    link = robot.link()
    assert not link.connected and "servo 4 overload" in link.detail
    robot.close()


def test_too_fast_commands_are_slowed():
    fake = FakeDriver()
    robot = RealBackend(real_cfg(max_step_slack=1.0), driver=fake)
    robot.connect()
    target = D.home.copy()
    target[0] += 1.0  # one radian of waist in one step
    robot.command(target)
    sent = D.from_native(fake.written[-1], "real")
    step = sent[0] - D.home[0]
    assert 0 < step <= np.pi * 2 * 0.02 + 1e-9  # at most vmax over (up to) 2 periods
    assert robot.slowed_commands == 1
    np.testing.assert_allclose(np.delete(sent, 0), np.delete(D.home, 0), atol=1e-12)
    robot.close()


def test_gripper_calibration_override():
    fake = FakeDriver()
    cfg = real_cfg()
    cfg.real.gripper = GripperCalibration(closed=-0.5, open=1.5)
    robot = RealBackend(cfg, driver=fake)
    robot.connect()
    q = robot.read().qpos
    q[6], q[13] = 0.25, 1.0
    robot.command(q)
    assert fake.written[-1][6] == pytest.approx(0.0)  # -0.5 + 0.25 * 2.0
    assert fake.written[-1][13] == pytest.approx(1.5)
    robot.close()


def test_readings_that_are_not_joints_are_ignored():
    class Broken(FakeDriver):
        def read_joints(self):
            r = super().read_joints()
            r.positions[3] = np.nan
            return r

    driver = Broken()
    robot = RealBackend(real_cfg(), driver=driver)
    with pytest.raises(RobotError, match="NaN"):
        robot.connect()
    robot.close()
    assert driver.closed == 1  # opened, then failed: still closed again


def test_use_before_connect_is_a_clear_error():
    robot = RealBackend(real_cfg(), driver=FakeDriver())
    with pytest.raises(RobotError, match="connect"):
        robot.read()


def test_the_twins_scripted_policy_is_refused_on_hardware():
    robot = RealBackend(real_cfg(), driver=FakeDriver())
    with pytest.raises(RobotError, match="--policy"):
        robot.scripted_policy()


def test_a_write_that_times_out_but_lands_bounds_the_next_one_too():
    """The servos may have taken a command whose write timed out: the next command keeps
    within one step of it as well as of the last confirmed one."""

    class LateWrite(FakeDriver):
        slow = False

        def write_joints(self, q):
            if self.slow:
                time.sleep(0.05)  # past reply_timeout_s, but it lands
            super().write_joints(q)

    fake = LateWrite()
    robot = RealBackend(real_cfg(max_step_slack=1.0, reply_timeout_s=0.02), driver=fake)
    robot.connect()
    q = D.home.copy()
    robot.command(q)
    fake.slow = True
    robot.command(q + 0.5)  # times out; the servos get it anyway
    time.sleep(0.06)
    fake.slow = False
    robot.command(q - 0.5)  # the other way: bounded from where the servos really are
    late, last = (D.from_native(w, "real") for w in fake.written[-2:])
    step = np.pi * 2 * 0.02 + 1e-9  # vmax over at most 2 periods
    assert np.all(np.abs(last - late)[[0, 1, 2, 7, 8, 9]] <= step)
    robot.close()


def test_a_lost_link_keeps_the_drivers_own_message():
    """A driver error (a servo rebooted) then silence: the link's detail names the driver's
    own message, not only the backend's 'driver still busy'; a good reading clears it."""
    fake = FakeDriver()
    robot = RealBackend(real_cfg(reply_timeout_s=0.02, link_timeout_s=0.08), driver=fake)
    robot.connect()
    fake.fail_next = "id 7 hardware error 0x20 (overload): rebooted"
    robot.read()
    fake.hang()
    for _ in range(3):
        robot.read()
    time.sleep(0.1)
    link = robot.link()
    assert not link.connected
    assert "id 7 hardware error 0x20 (overload): rebooted" in link.detail
    assert "timed out" in link.detail or "busy" in link.detail
    fake.resume()
    time.sleep(0.05)
    robot.read()
    robot.read()
    assert robot.link().connected and robot.driver_error == ""
    robot.close()
