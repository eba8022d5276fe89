"""Content checks at `check_hz`: pixels are asked for only when a frame is checked."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safety.camera import RgbMonitor
from safety.config import RgbConfig

TEXTURE = np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)
BLACK = np.zeros((64, 64, 3), np.uint8)


def _feed(mon, frames, steps, check_at=()):
    """50 Hz steps over a 30 Hz camera; frames(k) gives capture k's image."""
    calls, states = [], []
    for step in range(steps):
        t = step * 0.02
        k = math.floor(t * 30 + 1e-9)

        def pixels(k=k):
            calls.append(k)
            return frames(k)

        states.append(mon.update(t, pixels, k / 30, np.zeros(6), check_now=step in check_at))
    return calls, states


def test_at_10_hz_every_third_capture_is_checked_and_only_those_are_drawn():
    mon = RgbMonitor("cam_high/rgb", RgbConfig(check_hz=10.0))
    calls, states = _feed(mon, lambda k: TEXTURE + (k % 2), 50)  # 1 s: 30 captures
    assert calls == list(range(0, 30, 3))
    assert all(s.ok for s in states)


def test_every_frame_without_a_rate():
    mon = RgbMonitor("cam_high/rgb", RgbConfig(check_hz=None))
    calls, _ = _feed(mon, lambda k: TEXTURE, 50)
    assert calls == list(range(30))


def test_a_black_frame_between_checks_is_found_at_the_next_check():
    mon = RgbMonitor("cam_high/rgb", RgbConfig(check_hz=10.0))
    # Black from capture 4 (t = 0.133 s): the checks are at captures 0, 3, 6, ...
    calls, states = _feed(mon, lambda k: BLACK if k >= 4 else TEXTURE, 20)
    first_bad = next(i for i, s in enumerate(states) if not s.ok)
    assert first_bad * 0.02 == pytest.approx(0.2)  # capture 6 arrives at the 0.2 s step
    assert states[first_bad].cause == "blank" and 6 in calls and 4 not in calls


def test_a_request_step_checks_the_newest_frame_at_once():
    mon = RgbMonitor("cam_high/rgb", RgbConfig(check_hz=10.0))
    # A request at step 7 (t = 0.14 s, capture 4): checked there, not at the 10 Hz tick.
    calls, states = _feed(mon, lambda k: BLACK if k >= 4 else TEXTURE, 8, check_at={7})
    assert calls == [0, 3, 4] and not states[7].ok and states[6].ok
