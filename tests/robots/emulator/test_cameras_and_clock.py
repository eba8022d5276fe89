"""The emulator's physics keeps the wall clock (steps taken plus time given up add up to the
time it ran), and it asks for frames only of cameras a client has open."""

import time

import numpy as np

from robots.aloha.description import CAMERAS
from robots.aloha.drivers.camera import OpenCVCamera
from robots.aloha.emulator.aloha import EmulatedAloha
from robots.aloha.emulator.cameras import PictureCameras
from robots.aloha.emulator.physics import ServoPhysics


class Counted(PictureCameras):
    def __init__(self):
        super().__init__(lambda: {c: np.zeros((16, 16, 3), np.uint8) for c in CAMERAS},
                         CAMERAS)
        self.asked: list[tuple[str, ...]] = []

    def capture(self, stamp, cameras):
        self.asked.append(cameras)
        super().capture(stamp, cameras)


def test_frames_only_for_open_cameras_and_physics_on_the_wall_clock(tmp_path):
    cameras = Counted()
    emu = EmulatedAloha(tmp_path / "dev", ServoPhysics(dt=0.01), cameras=cameras,
                        camera_hz=20.0)
    emu.start(loop=False)
    cam = OpenCVCamera(emu.video.url("cam_high"))
    try:
        t0 = time.monotonic()
        emu.run(duration=0.3)
        assert cameras.asked == []  # nobody looks: nothing is drawn
        cam.start()
        t = time.monotonic()
        while cam.frames < 2 and time.monotonic() - t < 10.0:
            emu.run(duration=0.1)
        ran = time.monotonic() - t0
    finally:
        cam.stop()
        emu.stop()
    assert cam.frames >= 2
    assert cameras.asked and set(cameras.asked) == {("cam_high",)}
    timing = emu.timing()
    # every 10 ms of the run is a physics step taken or time given up (a late loop)
    assert abs(timing["sim_s"] + timing["lost_s"] - ran) < 0.15


def test_the_config_it_writes_tells_the_monitors_its_frame_rate(tmp_path):
    import pytest

    from robots.aloha.config import RealConfig, RobotConfig

    emu = EmulatedAloha(tmp_path / "dev", ServoPhysics(), cameras=Counted(), camera_hz=15.0)
    emu.start()
    try:
        cfg = emu.robot_config()
    finally:
        emu.stop()
    robot = RobotConfig(backend="real", cameras=cfg["cameras"], real=RealConfig(**cfg["real"]))
    assert robot.camera_period_s == pytest.approx(1 / 15)
    assert "depth_cameras" not in cfg["real"]["driver_args"]  # these cameras give no depth
    with pytest.raises(ValueError, match="real.camera_hz"):
        RealConfig(camera_hz=0.0)
