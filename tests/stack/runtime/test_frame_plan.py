"""The frame plan asks the loop's readers, before a frame exists, whether they will read
it: what they say must be what they then do (a twin on the wall clock draws exactly the
frames so named beside the loop, and the loop draws any other it reads)."""

from __future__ import annotations

import math

import numpy as np

from robots.aloha.interface import CameraFrame, Observation
from safety.camera import RgbMonitor
from safety.config import RgbConfig
from stack.recorder.images import FramePicker, RecordingConfig

PERIOD, DT = 1 / 30, 0.02


def stamps_read(steps: int) -> list[float]:
    """The newest capture's stamp at each 50 Hz step of a 30 Hz camera (sim time)."""
    out = []
    for k in range(steps):
        t = k * DT
        tick = math.floor(t / PERIOD + 1e-9)
        out.append(round(math.ceil(tick * PERIOD / DT - 1e-9) * DT, 6))
    return out


def test_a_monitor_checks_exactly_the_frames_it_said_it_would():
    rng = np.random.default_rng(0)
    mon = RgbMonitor("cam/rgb", RgbConfig(period_s=PERIOD))
    predicted, checked, last = [], [], None
    for k, stamp in enumerate(stamps_read(150)):
        if stamp != last and mon.would_check(stamp):
            predicted.append(stamp)
        forced = k % 37 == 0  # a request now and then: checked whatever check_hz says
        frame = rng.integers(0, 255, (16, 16, 3), dtype=np.uint8)
        before = len(checked)
        mon.update(k * DT, lambda f=frame, s=stamp: checked.append(s) or f, stamp,
                   check_now=forced)
        if forced and len(checked) > before and predicted[-1:] != [stamp]:
            predicted.append(stamp)  # the policy's read (the plan names it apart)
        last = stamp
    assert predicted == checked and 29 <= len(checked) <= 36  # about 10 Hz for 3 s


def test_a_monitor_asked_about_a_frame_after_one_coming_answers_as_after_that_one():
    mon = RgbMonitor("cam/rgb", RgbConfig(period_s=PERIOD))
    mon.update(0.0, np.zeros((8, 8, 3), np.uint8), 0.0)  # checked at 0
    assert mon.would_check(0.1) and not mon.would_check(0.04)
    assert not mon.would_check(0.14, after=0.1)  # 0.1 is checked first, 0.14 too soon
    assert mon.would_check(0.2, after=0.1)
    assert mon.would_check(0.14, after=0.04)  # 0.04 is not checked: 0.14 is due


def test_a_recorder_keeps_exactly_the_frames_it_said_it_would():
    picker = FramePicker(RecordingConfig(image_hz=5.0, image_cameras=["cam_high"]), PERIOD)
    cams = ("cam_high", "cam_left_wrist")
    predicted, kept, last = [], [], None
    for stamp in stamps_read(150):
        if stamp != last:
            predicted += [(c, stamp) for c in sorted(picker.cameras_due(stamp, cams, {}))]
        rgb, depth = np.zeros((8, 8, 3), np.uint8), np.ones((8, 8), np.float32)
        obs = Observation(stamp, np.zeros(14), np.zeros(14),
                          {c: CameraFrame(rgb, stamp, depth, stamp) for c in cams})
        kept += sorted({(c, s) for (c, _), (_, s) in picker.pick(obs).items()})
        last = stamp
    assert predicted == kept and 13 <= len(kept) <= 16  # cam_high at 5 Hz for 3 s
    assert picker.cameras_due(10.0, cams, {"cam_high": 9.99}) == set()  # kept first
