"""Camera stream monitors: is the newest frame fresh, arriving, changing, and usable?

One monitor per stream (an RGB or a depth stream of one camera), fed every control
step with what the robot delivered: the newest frame (None when none arrived) and its
capture stamp, the robot clock, and the joints that move this camera.

- stale: the newest frame is older than `failed_periods` camera periods. A delayed
  camera (frames arrive late with their own old stamps) is stale in the same way.
- dropout: the share of recent steps that delivered no frame at all.
- frozen: frames keep arriving with new stamps but the image does not change while
  the joints that move this camera moved (a still scene is not a frozen camera).
- per-frame checks on each new frame: RGB blank (no texture at all) or malformed,
  depth validity (share of valid pixels, range, Inf, noise).

Per-frame measures run once per new frame (a 30 Hz camera read at 50 Hz repeats its
frame), or on new frames at most `check_hz` often; the time-based checks run every step.
A frame may come as a zero-argument callable that makes its pixels (the twin draws only
what is read): it is called only when the frame is checked.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np

from safety import frames
from safety.config import DepthConfig, RgbConfig, StreamConfig
from safety.health import FUTURE_TOLERANCE_S, OK, HealthState, check, failed, worst

Frame = np.ndarray | Callable[[], np.ndarray] | None  # None: no frame arrived


class StreamMonitor:
    """Staleness, dropouts and frozen frames; subclasses add their per-frame checks."""

    def __init__(self, name: str, cfg: StreamConfig) -> None:
        self.name = name
        self.cfg = cfg
        self._newest = math.nan  # stamp of the newest frame seen
        self._checked = math.nan  # stamp of the newest frame whose content was checked
        self._drops: deque[bool] = deque(maxlen=cfg.dropout_window)
        self._thumb: np.ndarray | None = None
        self._q_prev: np.ndarray | None = None
        self._same_since = math.nan  # stamp since which the image has not changed
        self._q_ref: np.ndarray | None = None  # joints when it stopped changing
        self._moved = 0.0  # largest joint displacement since then
        self._frame = OK  # grade of the newest frame's own checks

    # -- per stream kind ----------------------------------------------------------
    def _grade_frame(self, frame: np.ndarray) -> tuple[HealthState, np.ndarray | None]:
        """Checks on one new frame and its thumbnail for frame differences."""
        raise NotImplementedError

    frozen_diff: float = 0.0

    # -- every step -----------------------------------------------------------------
    def update(
        self, t: float, frame: Frame, stamp: float, q: np.ndarray | None = None,
        check_now: bool = False,
    ) -> HealthState:
        """`check_now`: check the newest frame's content in this step whatever `check_hz`
        says (the policy is about to be given it)."""
        self._drops.append(frame is None)
        if frame is not None:
            if not math.isfinite(stamp):
                self._frame = failed("invalid", "frame without a capture stamp")
            elif stamp > t + FUTURE_TOLERANCE_S:  # a broken clock: trusting it would make
                # every later, honest frame look old and stop all checks of this stream
                self._frame = failed("invalid", f"frame stamped {stamp - t:.3f} s in the future")
            elif not stamp < self._newest:  # the newest frame (new, or read again)
                self._newest = stamp
                if stamp != self._checked and (check_now or self._check_due(stamp)):
                    self._on_checked_frame(frame, stamp, q)
            # An older stamp than one already seen is a late frame: it changes nothing.
        if self._q_ref is not None and q is not None:
            self._moved = max(self._moved, float(np.max(np.abs(q - self._q_ref))))
        return worst(self._staleness(t), self._dropouts(), self._frozen(), self._frame)

    def would_check(self, stamp: float, after: float | None = None) -> bool:
        """Whether a frame stamped `stamp` would have its content checked at the `check_hz`
        rate (a twin on the wall clock draws such frames ahead); `after`: the stamp of a
        frame that arrives before it (checked first if due)."""
        if after is not None and self.would_check(after):
            return stamp > after and self._check_due(stamp, checked=after)
        return (not stamp < self._newest and stamp != self._checked
                and math.isfinite(stamp) and self._check_due(stamp))

    def _on_checked_frame(self, frame: Frame, stamp: float, q: np.ndarray | None) -> None:
        prev_stamp, self._checked = self._checked, stamp
        self._frame, thumb = self._grade_frame(frame() if callable(frame) else frame)
        same = (
            thumb is not None
            and self._thumb is not None
            and frames.mean_abs_diff(thumb, self._thumb) < self.frozen_diff
        )
        if not same:
            self._same_since, self._q_ref, self._moved = math.nan, None, 0.0
        elif math.isnan(self._same_since):
            # The image stopped changing with the previous frame: measure from there.
            self._same_since = prev_stamp
            self._q_ref = self._q_prev if self._q_prev is not None else q
            self._moved = 0.0
        self._thumb = thumb
        self._q_prev = None if q is None else np.array(q, dtype=np.float64)

    def _check_due(self, stamp: float, checked: float | None = None) -> bool:
        hz = self.cfg.check_hz
        checked = self._checked if checked is None else checked
        if hz is None or math.isnan(checked):
            return True
        # Half a camera period of slack: a 30 Hz camera checked at 10 Hz, every 3rd frame.
        return stamp - checked >= 1.0 / hz - 0.5 * self.cfg.period_s

    def _staleness(self, t: float) -> HealthState:
        if math.isnan(self._newest):
            return failed("dropout", "no frame received yet")
        p = self.cfg.period_s
        return check("stale", "newest frame age", t - self._newest,
                     self.cfg.degraded_periods * p, self.cfg.failed_periods * p, " s")

    def _dropouts(self) -> HealthState:
        share = sum(self._drops) / len(self._drops)
        return check("dropout", "share of steps without a frame", share,
                     self.cfg.dropout_degraded, self.cfg.dropout_failed)

    def _frozen(self) -> HealthState:
        if math.isnan(self._same_since):
            return OK
        still_for = self._checked - self._same_since  # known unchanged up to the last check
        moved = self._moved >= self.cfg.frozen_motion
        if still_for >= self.cfg.frozen_s and moved:
            return failed("frozen", f"image unchanged for {still_for:.2f} s while the joints "
                          f"that move this camera moved {self._moved:.3f}")
        lone = self.cfg.frozen_without_motion_s
        if lone is not None and still_for >= lone:
            return failed("frozen", f"image unchanged for {still_for:.2f} s")
        return OK


class RgbMonitor(StreamMonitor):
    def __init__(self, name: str, cfg: RgbConfig) -> None:
        super().__init__(name, cfg)
        self.frozen_diff = cfg.frozen_diff
        self.rgb_cfg = cfg

    def _grade_frame(self, frame: np.ndarray) -> tuple[HealthState, np.ndarray | None]:
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            return failed("invalid", f"RGB frame of shape {frame.shape} and dtype {frame.dtype}, "
                          "expected H x W x 3 uint8"), None
        thumb = frames.rgb_thumb(frame)
        sharp = frames.sharpness(thumb)
        if sharp < self.rgb_cfg.blank_sharpness:
            return failed("blank", f"blank image (sharpness {sharp:.3g}, "
                          f"limit {self.rgb_cfg.blank_sharpness:g})"), thumb
        return OK, thumb


class DepthMonitor(StreamMonitor):
    def __init__(self, name: str, cfg: DepthConfig, cam: str = "*") -> None:
        super().__init__(name, cfg)
        self.frozen_diff = cfg.frozen_diff
        self.depth_cfg = cfg
        self.valid_ok, self.valid_failed = cfg.valid_bounds(cam)

    def _grade_frame(self, frame: np.ndarray) -> tuple[HealthState, np.ndarray | None]:
        c = self.depth_cfg
        if frame.ndim != 2 or frame.dtype.kind != "f":
            return failed("invalid", f"depth frame of shape {frame.shape} and dtype "
                          f"{frame.dtype}, expected H x W float metres"), None
        s = frames.depth_stats(frame, c.min_range_m, c.max_range_m, c.subsample)
        grades = [
            check("holes", "share of valid depth pixels", s.valid, self.valid_ok,
                  self.valid_failed),
            check("range", "share of depth readings out of range", s.out_of_range,
                  c.out_of_range_ok, c.out_of_range_failed),
            check("nonfinite", "share of Inf depth pixels", s.inf, 0.0, c.inf_failed),
        ]
        if not math.isnan(s.noise_m):
            grades.append(check("noise", "depth noise", s.noise_m, c.noise_ok_m,
                                c.noise_failed_m, " m"))
        return worst(*grades), s.thumb
