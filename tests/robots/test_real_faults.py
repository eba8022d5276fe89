"""The real backend against misbehaving drivers: junk, clocks from the future, failing writes,
calls that never return. None of it may raise out of the backend, hang it, or move the robot
too fast."""

import os
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from robots.aloha.config import GripperCalibration, RealConfig, RobotConfig
from robots.aloha.description import load_description
from robots.aloha.driver import Channel, DriverError
from robots.aloha.real_backend import RealBackend
from tests.robots.fake_driver import FakeDriver

D = load_description()
REPO = Path(__file__).resolve().parents[2]
CAM = "cam_high"


def backend(driver, **kw) -> RealBackend:
    robot = RealBackend(RobotConfig(backend="real", real=RealConfig(**kw)), driver=driver)
    robot.connect()
    return robot


class Faulty(FakeDriver):
    """A FakeDriver whose `fault` (if set) replaces what read_camera / read_joints return."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.cam_fault = None  # reading -> what read_camera returns (may raise or block)
        self.joint_fault = None
        self.write_fault = None
        self.stuck = threading.Event()  # what a blocking fault waits on; set at the end

    def read_camera(self, name):
        r = super().read_camera(name)
        return self.cam_fault(r) if self.cam_fault and name == CAM else r

    def read_joints(self):
        r = super().read_joints()
        return self.joint_fault(r) if self.joint_fault else r

    def write_joints(self, q):
        if self.write_fault:
            self.write_fault()
        super().write_joints(q)


def _raise(r):
    raise DriverError("v4l2 select timeout")


def _set(**fields):
    def fault(r):
        for k, v in fields.items():
            setattr(r, k, v(r) if callable(v) else v)
        return r

    return fault


CAMERA_FAULTS = {  # name: (fault, the streams it spoils, counted as an invalid frame)
    "returns None": (lambda r: None, {"rgb", "depth"}, False),
    "raises": (_raise, {"rgb", "depth"}, False),
    "returns a tuple": (lambda r: (1, 2), {"rgb", "depth"}, True),
    "rgb float": (_set(rgb=lambda r: r.rgb.astype(np.float32)), {"rgb"}, True),
    "rgb gray": (_set(rgb=lambda r: r.rgb[..., 0]), {"rgb"}, True),
    "rgb 4 channels": (_set(rgb=lambda r: np.zeros((48, 64, 4), np.uint8)), {"rgb"}, True),
    "rgb empty": (_set(rgb=np.zeros((0, 0, 3), np.uint8)), {"rgb"}, True),
    "rgb a list": (_set(rgb=[[1, 2, 3]]), {"rgb"}, True),
    "rgb stamp NaN": (_set(rgb_stamp=float("nan")), {"rgb"}, True),
    "stamps None": (_set(rgb_stamp=None, depth_stamp=None), {"rgb", "depth"}, True),
    "stamps in the future": (
        _set(rgb_stamp=lambda r: r.rgb_stamp + 100, depth_stamp=lambda r: r.depth_stamp + 100),
        {"rgb", "depth"},
        True,
    ),
    "depth None": (_set(depth=None), {"depth"}, False),
    "depth empty": (_set(depth=np.zeros((0, 0), np.float32)), {"depth"}, True),
    "depth 3-D": (_set(depth=lambda r: r.depth[..., None]), {"depth"}, True),
    "depth smaller than rgb": (_set(depth=lambda r: r.depth[:10, :7]), {"depth"}, True),
    "depth of objects": (_set(depth=np.full((48, 64), "x", dtype=object)), {"depth"}, True),
    "depth of strings": (_set(depth=np.full((48, 64), "x")), {"depth"}, True),
}


@pytest.mark.parametrize("name", list(CAMERA_FAULTS))
def test_a_bad_camera_read_repeats_the_last_valid_frame_with_its_stamp(name):
    fault, spoiled, counted = CAMERA_FAULTS[name]
    fake = Faulty()
    robot = backend(fake)
    good = robot.read().cams[CAM]
    fake.cam_fault = fault
    for _ in range(3):
        time.sleep(0.002)  # honest stamps move on
        frame = robot.read().cams[CAM]
        for stream in ("rgb", "depth"):
            image, stamp = getattr(frame, stream), getattr(frame, f"{stream}_stamp")
            if stream in spoiled:  # the last valid one, its age for the monitors to judge
                assert image is getattr(good, stream) and stamp == getattr(good, f"{stream}_stamp")
            else:
                assert stamp > getattr(good, f"{stream}_stamp")
    assert frame.rgb.dtype == np.uint8 and frame.depth.dtype == np.float32
    assert (robot.invalid_frames >= 3) == counted
    if name == "raises":
        assert "v4l2 select timeout" in robot.last_camera_error
    assert robot.link().connected  # a camera is not the joint link
    fake.cam_fault = None
    time.sleep(0.002)
    assert robot.read().cams[CAM].rgb_stamp > good.rgb_stamp  # and it comes back
    robot.close()


def test_a_camera_that_hangs_repeats_its_last_frame_and_costs_one_timeout():
    fake = Faulty()
    robot = backend(fake, reply_timeout_s=0.02)
    good = robot.read().cams[CAM]
    fake.cam_fault = lambda r: fake.stuck.wait() and r
    t0 = time.monotonic()
    frames = [robot.read().cams[CAM] for _ in range(5)]
    assert time.monotonic() - t0 < 0.5  # one timeout, then busy at once
    assert all(f.rgb is good.rgb and f.rgb_stamp == good.rgb_stamp for f in frames)
    fake.stuck.set()
    robot.close()


def test_a_stream_that_never_gave_a_valid_frame_stays_none():
    fake = Faulty()
    fake.cam_fault = _set(depth=np.zeros((0, 0), np.float32))
    robot = backend(fake)
    frame = robot.read().cams[CAM]
    assert frame.rgb is not None and frame.depth is None and np.isnan(frame.depth_stamp)
    fake.cam_fault = lambda r: None
    frame = robot.read().cams[CAM]
    assert frame.rgb is not None and frame.depth is None
    robot.close()


def test_frames_handed_out_are_not_the_backends_own():
    fake = Faulty()
    robot = backend(fake)
    robot.read().cams[CAM].rgb_stamp = 0.0  # the stack's fault wrappers edit frames
    fake.cam_fault = lambda r: None
    assert robot.read().cams[CAM].rgb_stamp > 0.0
    robot.close()


def test_one_joint_reading_from_the_future_does_not_freeze_the_joints():
    fake = Faulty()
    robot = backend(fake)
    first = robot.read()
    fake.joint_fault = _set(stamp=lambda r: r.stamp + 100.0)
    robot.read()
    fake.joint_fault = None
    q = first.qpos.copy()
    q[0] += 0.05
    robot.command(q)  # the fake's servos get there at once
    time.sleep(0.002)
    later = robot.read()
    assert first.stamp < later.stamp < robot.now() + 0.05
    assert later.qpos[0] == pytest.approx(q[0])
    assert robot.invalid_readings == 1
    robot.close()


def test_joint_readings_from_the_future_lose_the_link():
    fake = Faulty()
    robot = backend(fake, link_timeout_s=0.05)
    fake.joint_fault = _set(stamp=lambda r: r.stamp + 100.0)
    for _ in range(4):
        robot.read()
        time.sleep(0.02)
    link = robot.link()
    assert not link.connected and "in the future" in link.detail
    robot.close()


@pytest.mark.parametrize(
    "junk",
    [_set(stamp=None), _set(positions="abc"), _set(velocities=[[1], [2, 3]])],
    ids=["stamp None", "positions a string", "velocities ragged"],
)
def test_joint_junk_never_raises_out_of_read(junk):
    fake = Faulty()
    robot = backend(fake)
    first = robot.read()
    fake.joint_fault = junk
    assert robot.read().stamp == first.stamp
    assert robot.invalid_readings == 1
    robot.close()


@pytest.mark.parametrize("error", [DriverError("write refused"), RuntimeError("bus error")])
def test_writes_that_keep_failing_lose_the_link(error):
    fake = Faulty()
    robot = backend(fake, link_timeout_s=0.05)
    q = robot.read().qpos

    def fail():
        raise error

    fake.write_fault = fail
    for _ in range(5):
        robot.read()  # reads still answer
        robot.command(q)
        time.sleep(0.02)
    link = robot.link()
    assert not link.connected
    assert "no command went through" in link.detail and str(error) in link.detail
    fake.write_fault = None
    robot.command(q)
    assert robot.link().connected  # one write through: the link is back
    robot.close()


def test_hold_after_a_spiked_reading_is_slew_limited():
    fake = Faulty()
    robot = backend(fake, max_step_slack=1.0)
    q = robot.read().qpos
    robot.command(q)
    fake.joint_fault = _set(positions=lambda r: r.positions + np.eye(14)[2] * 1.0)
    robot.read()  # one reading 1 rad off on the left elbow
    robot.hold()
    sent = D.from_native(fake.written[-1], "real")
    assert abs(sent[2] - q[2]) <= D.vmax[2] * 2 * robot.period + 1e-9
    robot.close()


def test_close_tries_torque_off_even_when_the_bus_is_stuck():
    fake = Faulty()
    robot = backend(fake, reply_timeout_s=0.02)
    fake.joint_fault = lambda r: fake.stuck.wait() and r
    robot.read()  # stuck from here on
    t0 = time.monotonic()
    robot.close()
    assert time.monotonic() - t0 < 0.5
    assert fake.closed == 1
    fake.stuck.set()


def test_a_channel_keeps_one_call_in_flight_and_its_late_answer():
    ch = Channel("test")
    release = threading.Event()
    assert ch.call(0.01, lambda: release.wait() and 7) == ("timeout", None)
    assert ch.call(0.01, lambda: 8) == ("busy", None)
    assert ch.late_result() is None
    release.set()
    time.sleep(0.05)
    assert ch.late_result() == ("ok", 7)
    assert ch.late_result() is None
    status, err = ch.call(0.5, lambda: 1 / 0)
    assert status == "error" and isinstance(err, ZeroDivisionError)
    ch.close()


HANGING = """
    import threading
    from robots.aloha.config import RealConfig, RobotConfig
    from robots.aloha.errors import RobotError
    from robots.aloha.real_backend import RealBackend
    from tests.robots.fake_driver import FakeDriver

    def forever(*a):
        threading.Event().wait()

    class Hangs(FakeDriver):
        def __init__(self, where):
            super().__init__()
            self.where = where
            self.reads = 0

        def open(self):
            forever() if self.where == "open" else super().open()

        def read_joints(self):
            self.reads += 1
            return forever() if self.reads > 1 else super().read_joints()

        read_camera = write_joints = close = forever

    cfg = RobotConfig(backend="real", real=RealConfig(open_timeout_s=0.2, reply_timeout_s=0.02))
    robot = RealBackend(cfg, driver=Hangs("{where}"))
    try:
        robot.connect()
        obs = robot.read()
        robot.command(obs.qpos)
        robot.hold()
    except RobotError as e:
        print(e)
    robot.close()
    print("exiting")
"""


@pytest.mark.parametrize("where", ["open", "everything after open"])
def test_the_process_exits_though_a_driver_call_never_returns(where):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    code = textwrap.dedent(HANGING).replace("{where}", where)
    t0 = time.monotonic()
    try:
        done = subprocess.run(
            [sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True,
            timeout=20,
        )
    except subprocess.TimeoutExpired:
        pytest.fail("the process hung at exit on a driver call that never returns")
    assert done.returncode == 0, done.stderr
    assert "exiting" in done.stdout
    assert time.monotonic() - t0 < 10  # about 1.5 s of imports; it was forever


def test_a_gripper_calibration_with_no_span_is_refused():
    with pytest.raises(ValueError, match="closed and open must be two different"):
        GripperCalibration(closed=0.5, open=0.5)
    with pytest.raises(ValueError, match="closed and open must be two different"):
        GripperCalibration(closed=0.5, open=float("nan"))
    assert GripperCalibration(closed=-0.6, open=1.5).open == 1.5

