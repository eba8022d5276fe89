"""The fault-spec grammar and the injectors at each boundary."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from robots.aloha.interface import CameraFrame, LinkHealth, Observation
from stack.errors import UserError
from stack.faults.camera import injector
from stack.faults.grammar import describe, parse_fault
from stack.faults.plan import FaultPlan

# -- grammar ----------------------------------------------------------------------------


@pytest.mark.parametrize("spec,expect", [
    ("depth:cam_high:drop@2.0", ("depth", "cam_high", "drop", None, 2.0, math.inf)),
    ("rgb:cam_left_wrist:freeze@3.0", ("rgb", "cam_left_wrist", "freeze", None, 3.0, math.inf)),
    ("depth:*:noise=0.05@1.0-4.0", ("depth", "*", "noise", 0.05, 1.0, 4.0)),
    ("rgb:cam_high:delay=0.3@2.0", ("rgb", "cam_high", "delay", 0.3, 2.0, math.inf)),
    ("policy:stall=1.5@4.0", ("policy", None, "stall", 1.5, 4.0, math.inf)),
    ("policy:nan@5.0", ("policy", None, "nan", None, 5.0, math.inf)),
    ("link:drop@6.0-6.5", ("link", None, "drop", None, 6.0, 6.5)),
    ("depth:cam_high:holes@1", ("depth", "cam_high", "holes", 0.8, 1.0, math.inf)),
    ("depth:cam_high:range@1", ("depth", "cam_high", "range", 1000.0, 1.0, math.inf)),
    ("depth:*:flicker=0.2@1-3", ("depth", "*", "flicker", 0.2, 1.0, 3.0)),
    ("policy:slow=0.2@0-9", ("policy", None, "slow", 0.2, 0.0, 9.0)),
    ("joints:2:spike=0.4@3", ("joints", "left_elbow", "spike", 0.4, 3.0, math.inf)),
    ("joints:right_wrist_angle:spike=0.4@3", ("joints", "right_wrist_angle", "spike", 0.4, 3.0,
                                              math.inf)),
])
def test_valid_specs_parse(spec, expect):
    f = parse_fault(spec)
    assert (f.domain, f.target, f.kind, f.value, f.start, f.end) == expect
    assert describe(f)


@pytest.mark.parametrize("spec,says", [
    ("depth:cam_high:drop", "missing '@'"),
    ("depth:cam_high:drop@", "missing the time"),
    ("depth:cam_hgh:drop@2", "unknown camera 'cam_hgh'"),
    ("lidar:cam_high:drop@2", "unknown target 'lidar'"),
    ("depth:cam_high:melt@2", "unknown depth fault 'melt'"),
    ("depth:drop@2", "should read depth:CAM:FAULT"),
    ("policy:cam_high:nan@2", "should read policy:FAULT"),
    ("rgb:cam_high:delay@2", "needs a value"),
    ("rgb:cam_high:drop=3@2", "takes no value"),
    ("depth:*:holes=1.5@2", "must be in (0, 1]"),
    ("depth:*:noise=-1@2", "must be > 0"),
    ("depth:*:noise=abc@2", "is not a number"),
    ("depth:*:drop@soon", "start time 'soon' is not a number"),
    ("depth:*:drop@4-2", "must be after the start time"),
    ("depth:*:drop@nan", "must be finite"),
    ("joints:99:spike=1@2", "unknown joint '99'"),
    ("joints:2:spike=0@2", "must be nonzero"),
])
def test_malformed_specs_are_one_clear_line(spec, says):
    with pytest.raises(UserError) as e:
        parse_fault(spec)
    msg = str(e.value)
    assert says in msg and "\n" not in msg
    assert msg.startswith(f"fault spec '{spec}'") and "write rgb|depth:CAM:FAULT" in msg


# -- camera injectors -------------------------------------------------------------------
def frames(n=6, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        rgb = rng.integers(0, 255, (8, 8, 3), dtype=np.uint8)
        depth = rng.uniform(0.5, 1.0, (8, 8)).astype(np.float32)
        rgb.flags.writeable = depth.flags.writeable = False  # as the twin delivers them
        out.append((k * 0.1, rgb, depth))
    return out


def feed(spec, stream="depth", cam="cam_high", seed=0, n=6):
    inj = injector(parse_fault(spec), seed)
    return [(t, *inj.apply(cam, stream, rgb if stream == "rgb" else depth, t, t))
            for t, rgb, depth in frames(n)]


def test_untargeted_streams_and_times_are_untouched():
    src = frames()
    for spec, cam, stream in [("depth:cam_high:nan@0", "cam_left_wrist", "depth"),
                              ("depth:cam_high:nan@0", "cam_high", "rgb"),
                              ("depth:cam_high:nan@9", "cam_high", "depth")]:
        inj = injector(parse_fault(spec))
        for t, rgb, depth in src:
            frame = rgb if stream == "rgb" else depth
            out, stamp = inj.apply(cam, stream, frame, t, t)
            assert out is frame and stamp == t


def test_drop_delivers_nothing_and_keeps_the_old_stamp():
    out = feed("depth:cam_high:drop@0.25")
    assert [o[1] is None for o in out] == [False] * 3 + [True] * 3
    assert [o[2] for o in out[3:]] == [0.2] * 3


def test_freeze_repeats_the_last_image_with_new_stamps():
    src, out = frames(), feed("rgb:cam_high:freeze@0.25-0.45", stream="rgb")
    assert np.array_equal(out[3][1], src[2][1]) and np.array_equal(out[4][1], src[2][1])
    assert [o[2] for o in out] == [t for t, _, _ in src]
    assert np.array_equal(out[5][1], src[5][1])  # the window is over


def test_delay_delivers_old_frames_with_their_old_stamps():
    src = frames(10)
    inj = injector(parse_fault("depth:*:delay=0.3@0.5"))
    got = [inj.apply("cam_high", "depth", d, t, t) for t, _, d in src]
    for k in range(5, 10):
        frame, stamp = got[k]
        assert stamp == pytest.approx(src[k - 3][0]) and np.array_equal(frame, src[k - 3][2])


def test_flicker_alternates_empty_and_good_frames():
    out = feed("depth:cam_high:flicker=0.2@0-1", n=6)
    empty = [bool(np.all(o[1] == 0)) for o in out]
    assert empty == [True, True, False, False, True, True]


def test_random_faults_are_seeded_and_stable_per_frame():
    a, b, c = (feed("depth:*:noise=0.05@0", seed=s) for s in (1, 1, 2))
    assert all(np.array_equal(x[1], y[1]) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0][1], c[0][1])
    inj = injector(parse_fault("depth:*:noise=0.05@0"), 1)
    _, _, d = frames(1)[0]
    first = inj.apply("cam_high", "depth", d, 0.0, 0.0)[0]
    again = inj.apply("cam_high", "depth", d, 0.0, 0.02)[0]  # same frame read again
    assert np.array_equal(first, again)
    assert np.std(first - d) == pytest.approx(0.05, rel=0.3)


def test_holes_nan_and_range_do_what_they_say():
    big = np.full((120, 160), 0.8, np.float32)
    holes = injector(parse_fault("depth:*:holes=0.4@0"), 0).apply("c", "depth", big, 0, 0)[0]
    assert 0.4 <= np.mean(holes == 0) < 0.55
    nan = injector(parse_fault("depth:*:nan=0.3@0"), 0).apply("c", "depth", big, 0, 0)[0]
    assert np.mean(np.isnan(nan)) == pytest.approx(0.3, abs=0.03)
    rng = injector(parse_fault("depth:*:range@0"), 0).apply("c", "depth", big, 0, 0)[0]
    assert np.allclose(rng, 800.0)
    assert np.all(big == 0.8)  # inputs are never changed


# -- policy wrapper -----------------------------------------------------------------------
class Policy:
    """A policy with the DESIGN face: a fixed chunk, whatever it sees."""

    name, horizon, action_dim, state_dim = "fixed", 17, 14, 14
    cameras = ("cam_high", "cam_left_wrist", "cam_right_wrist")
    image_size = 96
    uses_depth, supports_guidance = True, False
    num_action_tokens = capacity_ratio = None

    def __init__(self):
        self.calls = 0

    def infer(self, obs, z_mod=1, seed=0, guide=None):
        self.calls += 1
        return {"actions": np.ones((17, 14), np.float32), "routing": []}


def test_policy_faults_stall_once_slow_in_window_and_nan():
    now = [0.0]
    plan = FaultPlan(["policy:stall=1.5@4.0", "policy:slow=0.2@1.0-2.0", "policy:nan@5.0-5.5"])
    p = plan.wrap_policy(Policy(), clock=lambda: now[0])
    assert p.image_size == 96  # the policy's own attributes pass through
    extras, nans = {}, {}
    for t in [0.5, 1.0, 1.5, 2.0, 4.0, 4.5, 5.0, 5.6]:
        now[0] = t
        out = p.infer({}, z_mod=1, seed=0, guide=None)
        extras[t] = (out.get("timing") or {}).get("simulated_extra_s", 0.0)
        nans[t] = bool(np.isnan(out["actions"]).all())
    assert extras == {0.5: 0, 1.0: 0.2, 1.5: 0.2, 2.0: 0, 4.0: 1.5, 4.5: 0, 5.0: 0, 5.6: 0}
    assert [t for t, n in nans.items() if n] == [5.0]


def test_policy_stall_on_the_wall_clock_really_takes_longer():
    p = FaultPlan(["policy:stall=0.05@0"]).wrap_policy(Policy(), clock=lambda: 1.0,
                                                       realtime=True)
    t0 = time.monotonic()
    out = p.infer({})
    assert time.monotonic() - t0 >= 0.05 and "timing" not in out


# -- robot wrapper ------------------------------------------------------------------------
class Robot:
    """A small robot with the Robot protocol: joints follow commands, time advances."""

    def __init__(self):
        self.t = 0.0
        self.q = np.zeros(14)
        self.commands = 0

    def connect(self):
        pass

    def close(self):
        pass

    def now(self):
        return self.t

    def read(self):
        frame = CameraFrame(np.zeros((4, 4, 3), np.uint8), self.t, np.ones((4, 4), np.float32),
                            self.t)
        return Observation(self.t, self.q.copy(), np.zeros(14), {"cam_high": frame})

    def command(self, q):
        self.commands += 1
        self.q = np.array(q, dtype=np.float64)

    def hold(self):
        pass

    def link(self):
        return LinkHealth(True, 0.0)

    def advance(self, dt):
        self.t = round(self.t + dt, 9)


def test_link_drop_stops_readings_and_loses_commands():
    inner = Robot()
    robot = FaultPlan(["link:drop@0.1-0.2"]).wrap_robot(inner)
    stamps, links = [], []
    for k in range(15):
        obs = robot.read()
        stamps.append(obs.stamp)
        links.append(robot.link())
        robot.command(np.full(14, k * 0.01))
        robot.advance(0.02)  # passes through to the twin-like robot
    assert stamps[5:10] == [stamps[4]] * 5  # the last reading before the drop
    assert [lk.connected for lk in links] == [True] * 5 + [False] * 5 + [True] * 5
    assert links[9].last_reply_age_s == pytest.approx(0.1)
    assert inner.commands == 10 and robot.dropped_commands == 5
    assert stamps[10] == pytest.approx(0.2)


def test_joint_spike_once_or_in_a_window():
    inner = Robot()
    robot = FaultPlan(["joints:left_elbow:spike=0.4@0.05", "joints:11:spike=-0.3@0.1-0.14"]) \
        .wrap_robot(inner)
    readings = []
    for _ in range(10):
        readings.append(robot.read().qpos)
        robot.advance(0.02)
    assert [k for k, q in enumerate(readings) if q[2] != 0] == [3]
    assert readings[3][2] == pytest.approx(0.4)
    assert [k for k, q in enumerate(readings) if q[11] != 0] == [5, 6]


def test_camera_faults_in_the_robot_wrapper_for_backends_without_a_sensor_hook():
    robot = FaultPlan(["depth:cam_high:nan@0"]).wrap_robot(Robot(), with_cameras=True)
    f = robot.read().cams["cam_high"]
    assert np.isnan(f.depth).all() and not np.isnan(f.rgb).any()


def test_no_faults_no_wrappers():
    plan = FaultPlan([])
    p, r = Policy(), Robot()
    assert not plan and plan.wrap_policy(p, clock=lambda: 0.0) is p and plan.wrap_robot(r) is r
