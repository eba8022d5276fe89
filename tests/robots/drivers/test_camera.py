"""The driver's OpenCV camera on a video file the test writes, and on the emulator's MJPEG
stream: newest frame with its grab stamp, resized; a source that ends goes stale, never
blocks a read."""

import time

import cv2
import numpy as np

from robots.aloha.drivers.camera import OpenCVCamera
from robots.aloha.emulator.cameras import MjpegServer


def write_video(path, frames=20, size=(64, 48)):
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, size)
    for k in range(frames):
        img = np.zeros((size[1], size[0], 3), np.uint8)
        img[:, :, 2] = 10 * k  # red rises frame by frame (BGR on disk)
        out.write(img)
    out.release()


def wait_for(cam, n, timeout=5.0):
    t0 = time.monotonic()
    while cam.frames < n and time.monotonic() - t0 < timeout:
        time.sleep(0.01)


def test_a_video_file_gives_rgb_frames_resized_and_stamped(tmp_path):
    write_video(tmp_path / "cam.avi")
    cam = OpenCVCamera(str(tmp_path / "cam.avi"), size=(32, 24), reopen_s=10.0)
    t0 = time.monotonic()
    cam.start()
    wait_for(cam, 20)
    got = cam.read()
    rgb, stamp = got.rgb, got.rgb_stamp
    cam.stop()
    assert cam.frames == 20 and rgb.shape == (24, 32, 3) and rgb.dtype == np.uint8
    assert t0 <= stamp <= time.monotonic()
    assert rgb[..., 0].mean() > 150 and rgb[..., 2].mean() < 20  # red is channel 0 in RGB
    # the file ended: the frame stays, its stamp ages, and a read does not block
    t = time.monotonic()
    assert cam.read().rgb_stamp == stamp and time.monotonic() - t < 0.01
    assert cam.failures >= 1


def test_the_emulators_mjpeg_stream_opens_as_a_camera():
    server = MjpegServer(("cam_high",))
    server.start()
    cam = OpenCVCamera(server.url("cam_high"))
    try:
        cam.start()
        for _ in range(40):
            server.publish("cam_high", np.full((48, 64, 3), (200, 10, 10), np.uint8))
            time.sleep(0.02)
            if cam.frames >= 3:
                break
        assert cam.frames >= 3
        rgb = cam.read().rgb
        assert rgb.shape == (48, 64, 3) and abs(int(rgb[..., 0].mean()) - 200) < 10
    finally:
        cam.stop()
        server.stop()
