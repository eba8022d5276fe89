import threading

import numpy as np
import pytest

import twin
from twin.depth_noise import DepthNoise
from twin.sensors import CameraSensors


class DropDepth:
    """A fault: no depth frames from one camera after t0."""

    def __init__(self, cam, t0):
        self.cam, self.t0 = cam, t0

    def apply(self, cam, stream, frame, stamp, t):
        if cam == self.cam and stream == "depth" and t >= self.t0:
            return None, float("nan")
        return frame, stamp


class Log:
    def __init__(self):
        self.seen = []

    def apply(self, cam, stream, frame, stamp, t):
        self.seen.append((cam, stream, frame is None))
        return frame, stamp


@pytest.fixture(scope="module")
def world():
    w = twin.make_world("pick_vegetables", render=twin.RenderConfig(width=64, height=64), seed=1)
    yield w
    w.close()


def test_camera_rate_and_stamps(world):
    world.reset(1)
    s = CameraSensors(world, rate_hz=25.0)
    stamps = []
    for _ in range(50):  # 1 s at the 50 Hz control rate
        r = s.read()
        rgb, rgb_stamp, depth, depth_stamp = r["cam_high"]
        assert rgb.shape == (64, 64, 3) and depth.shape == (64, 64)
        assert rgb_stamp == depth_stamp <= world.time
        stamps.append(rgb_stamp)
        world.advance(0.02)
    assert len(set(stamps)) == 25
    assert not rgb.flags.writeable  # frames are read-only


def test_faults_apply_in_order_at_the_boundary(world):
    world.reset(1)
    s = CameraSensors(world, rate_hz=50.0)
    s.add_fault(DropDepth("cam_high", t0=0.1))
    log = Log()
    s.add_fault(log)
    assert s.read()["cam_high"][2] is not None
    world.advance(0.1)
    r = s.read()
    assert r["cam_high"][2] is None and np.isnan(r["cam_high"][3])
    assert r["cam_left_wrist"][2] is not None and r["cam_high"][0] is not None
    # The second fault saw the first one's output.
    assert ("cam_high", "depth", True) in log.seen
    with pytest.raises(ValueError, match="apply"):
        s.add_fault(object())


def test_noise_is_seeded_per_frame(world):
    def depth_after(seed):
        world.reset(1)
        s = CameraSensors(world, noise=DepthNoise("camera"), seed=seed)
        s.read()
        world.advance(0.1)
        return s.read()["cam_high"][2]

    a, b, c = depth_after(0), depth_after(0), depth_after(1)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert (a == 0).any()  # the camera model leaves holes


def test_noise_per_camera(world):
    world.reset(1)
    s = CameraSensors(world, noise={"cam_left_wrist": DepthNoise("pseudo")})
    clean = world.render()
    r = s.read()
    assert np.array_equal(r["cam_high"][2], clean["cam_high"][1])
    assert not np.array_equal(r["cam_left_wrist"][2], clean["cam_left_wrist"][1])
    with pytest.raises(ValueError, match="unknown camera"):
        CameraSensors(world, noise={"cam_low": DepthNoise("camera")})


def test_a_lazy_read_makes_only_the_frames_asked_for_and_the_same_pixels(world):
    world.reset(2)
    world.advance(0.2)
    eager = CameraSensors(world, noise=DepthNoise("camera"), seed=5).read()
    lazy_sensors = CameraSensors(world, noise=DepthNoise("camera"), seed=5)
    drawn = []
    renderer = world.renderer()
    draw = renderer.render_camera
    renderer.render_camera = lambda data, cam: drawn.append(cam) or draw(data, cam)
    try:
        lazy = lazy_sensors.read(lazy=True)
        assert drawn == []  # stamps only, no pixels yet
        rgb, rgb_stamp, depth, depth_stamp = lazy["cam_left_wrist"]
        assert callable(rgb) and callable(depth) and rgb_stamp == depth_stamp == world.time
        assert np.array_equal(depth(), eager["cam_left_wrist"][2])  # noise: same seed, tick
        assert np.array_equal(rgb(), eager["cam_left_wrist"][0])
        assert drawn == ["cam_left_wrist"]  # one draw gives both streams, kept
        world.advance(0.02)  # same tick of the 30 Hz clock: the capture's copy of the state
        again = lazy_sensors.read(lazy=True)["cam_high"]
        assert np.array_equal(again[0](), eager["cam_high"][0])
    finally:
        renderer.render_camera = draw


def test_only_the_newest_capture_can_still_be_drawn(world):
    world.reset(2)
    s = CameraSensors(world)
    old = s.read(lazy=True)["cam_high"][0]
    world.advance(0.04)  # the next tick: a new capture replaces the copy of the state
    s.read(lazy=True)
    with pytest.raises(RuntimeError, match="in the step that read it"):
        old()


def test_with_a_fault_installed_a_lazy_read_is_eager(world):
    world.reset(2)
    s = CameraSensors(world)
    s.add_fault(Log())
    rgb, _, depth, _ = s.read(lazy=True)["cam_high"]
    assert isinstance(rgb, np.ndarray) and isinstance(depth, np.ndarray)


def test_cameras_on_their_own_thread_deliver_the_pixels_of_each_capture(world):
    """The wall clock's cameras: each delivered capture has the pixels the caller's thread
    draws for it (same state, same noise); which captures arrive depends on the clock."""
    noise = DepthNoise(model="camera")
    world.reset(1)
    beside = CameraSensors(world, noise=noise, seed=4, own_thread=True)
    assert any(t.name == "twin-cameras" for t in threading.enumerate())
    here = CameraSensors(world, noise=noise, seed=4)
    for _ in range(6):
        first = beside.read()  # an episode's first frame is waited for: never None
        assert first["cam_high"][0] is not None
        world.advance(0.02)
    beside.close()
    assert not any(t.name == "twin-cameras" for t in threading.enumerate())
    stamp = first["cam_high"][1]
    world.reset(1)  # back to the delivered capture's state, drawn on this thread
    while world.time < stamp - 1e-9:
        here.read()
        world.advance(0.02)
    drawn = here.read()
    assert drawn["cam_high"][1] == stamp
    for cam in drawn:
        assert np.array_equal(drawn[cam][0], first[cam][0])
        assert np.array_equal(drawn[cam][2], first[cam][2])


def test_a_plan_draws_beside_the_reader_only_the_cameras_it_names(world):
    """own_thread with a plan: every tick is still a capture with its stamp; the planned
    cameras are drawn on the thread (arrays, ready), the others only when a reader asks
    (Pixels, counted); a planned capture is the newest for at least one read, and its
    pixels and noise are those the caller's thread draws for the same capture."""
    noise = DepthNoise(model="camera")
    world.reset(1)
    beside = CameraSensors(world, noise=noise, seed=4, own_thread=True)
    asked = []

    def due(stamp, coming):
        asked.append((stamp, dict(coming)))
        return {"cam_high"} if len(asked) % 3 == 1 else set()

    beside.plan(due)
    reads = []
    try:
        for _ in range(12):
            r = beside.read(lazy=True)
            reads.append((world.time, r))
            if isinstance(r["cam_high"][0], np.ndarray):  # drawn beside: keep it
                kept = r
            world.advance(0.02)
            assert beside.settle(30.0)  # let the thread finish (a slow wall clock)
        wrist = reads[-1][1]["cam_left_wrist"][0]
        assert callable(wrist)  # not planned: drawn by the reader, on first use
        wrist_pixels = wrist()
        stats = beside.stats()
    finally:
        beside.close()
    stamps = [r["cam_high"][1] for _, r in reads]
    assert stamps == sorted(stamps) and len(set(stamps)) >= 6  # the 30 Hz clock, in order
    assert stats["planned"] == stats["drawn_beside"] >= 2 and stats["dropped"] == 0
    assert stats["drawn_by_reader"] == 1
    here = CameraSensors(world, noise=noise, seed=4)
    world.reset(1)
    want = {}
    while world.time < reads[-1][0] + 1e-9:
        r = here.read()
        want[r["cam_high"][1]] = r
        world.advance(0.02)
    stamp = kept["cam_high"][1]
    np.testing.assert_array_equal(kept["cam_high"][0], want[stamp]["cam_high"][0])
    np.testing.assert_array_equal(kept["cam_high"][2], want[stamp]["cam_high"][2])
    last = reads[-1][1]["cam_left_wrist"][1]
    np.testing.assert_array_equal(wrist_pixels, want[last]["cam_left_wrist"][0])


def test_a_failing_camera_thread_is_said_at_the_read_not_waited_for(world):
    class Broken(DepthNoise):
        def apply(self, depth, rng, rgb=None):
            raise ArithmeticError("no noise today")

    world.reset(1)
    s = CameraSensors(world, noise=Broken(model="camera"), own_thread=True)
    try:
        with pytest.raises(RuntimeError, match="camera thread failed: ArithmeticError"):
            s.read()  # the episode's first capture: waited for, and its failure said
    finally:
        s.close()
