"""The emulated depth camera (FFV1 gray16le in NUT over TCP) read by the driver's PyAV depth
camera: millimetres arrive exactly, 0 mm is no reading (NaN), the newest frame wins; a
RealSense without pyrealsense2 is one clear error."""

import time

import numpy as np
import pytest

from robots.aloha.driver import DriverError
from robots.aloha.drivers.depth_camera import RealSenseCamera, StreamDepthCamera
from robots.aloha.emulator.depth_stream import DepthServer


def test_depth_arrives_lossless_in_millimetres():
    server = DepthServer(("cam_left_wrist",), rate_hz=30.0)
    server.start()
    cam = StreamDepthCamera(server.url("cam_left_wrist"))
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.07, 0.5, (24, 32)).astype(np.float32)  # a D405's range, metres
    depth[3, 4] = np.nan  # no reading
    try:
        assert not server.watched("cam_left_wrist")
        cam.start()
        t0 = time.monotonic()
        while cam.frames < 3 and time.monotonic() - t0 < 10.0:
            server.publish("cam_left_wrist", depth + 0.001 * cam.frames)
            time.sleep(0.03)
        assert server.watched("cam_left_wrist") and cam.frames >= 3, cam.last_error
        got = cam.read()
    finally:
        cam.stop()
        server.stop()
    assert got.rgb is None and got.depth.shape == (24, 32) and got.depth.dtype == np.float32
    assert np.isnan(got.depth[3, 4]) and np.isnan(got.depth).sum() == 1
    mm = np.round(got.depth * 1000.0)
    offsets = mm - np.round(depth * 1000.0)  # the frame is one of those published: a whole mm
    ok = np.isfinite(offsets)
    assert np.all(offsets[ok] == offsets[ok][0]) and 0 <= offsets[ok][0] <= 10
    assert got.depth_stamp <= time.monotonic()


def test_a_realsense_without_its_sdk_is_one_clear_error():
    try:
        import pyrealsense2  # noqa: F401
        pytest.skip("pyrealsense2 is installed here")
    except ImportError:
        pass
    with pytest.raises(DriverError, match="pip install pyrealsense2"):
        RealSenseCamera("123456")
