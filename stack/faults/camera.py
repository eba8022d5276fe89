"""Camera faults, applied by the sensor layer to each frame as it is read.

    frame, stamp = injector.apply(cam, stream, frame, stamp, t)

`stream` is "rgb" or "depth", `frame` the image (None when none arrived), `stamp` its
capture time and `t` the robot clock now. Each injector leaves streams it does not
target, and every frame outside its window, untouched; it watches them all the same,
since what a fault does depends on what came before (the frame to freeze on, the
frames to deliver late). Inputs are never modified in place. The same frame read twice
(a 30 Hz camera read at 50 Hz) gets the same corruption: random faults are seeded and
drawn once per new frame.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from stack.faults.grammar import Fault

Frame = np.ndarray | None


class CameraInjector:
    def __init__(self, fault: Fault, seed: Any = 0) -> None:
        self.fault = fault
        self.rng = np.random.default_rng(seed)
        self._cache: dict[str, tuple[float, Frame]] = {}  # cam -> (stamp, corrupted frame)

    def targets(self, cam: str, stream: str) -> bool:
        f = self.fault
        return stream == f.domain and f.target in ("*", cam)

    def apply(self, cam: str, stream: str, frame: Frame, stamp: float,
              t: float) -> tuple[Frame, float]:
        if not self.targets(cam, stream):
            return frame, stamp
        return self._apply(cam, frame, stamp, t, self.fault.active(t))

    def _apply(self, cam: str, frame: Frame, stamp: float, t: float,
               active: bool) -> tuple[Frame, float]:
        """Stateless corruptions: one draw per new frame, cached for repeated reads."""
        if not active or frame is None:
            return frame, stamp
        hit = self._cache.get(cam)
        if hit is not None and hit[0] == stamp:
            return hit[1], stamp
        out = self.corrupt(np.array(frame, copy=True))
        self._cache[cam] = (stamp, out)
        return out, stamp

    def corrupt(self, frame: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class Drop(CameraInjector):
    """No frame arrives; the newest the reader has stays the one before the fault."""

    def __init__(self, fault: Fault, seed: Any = 0) -> None:
        super().__init__(fault, seed)
        self._last: dict[str, float] = {}

    def _apply(self, cam, frame, stamp, t, active):
        if active:
            return None, self._last.get(cam, math.nan)
        if frame is not None:
            self._last[cam] = stamp
        return frame, stamp


class Freeze(CameraInjector):
    """The camera keeps sending the image it had when the fault began, with new stamps."""

    def __init__(self, fault: Fault, seed: Any = 0) -> None:
        super().__init__(fault, seed)
        self._prev: dict[str, np.ndarray] = {}
        self._held: dict[str, np.ndarray] = {}

    def _apply(self, cam, frame, stamp, t, active):
        if not active:
            self._held.pop(cam, None)
            if frame is not None:
                self._prev[cam] = frame.copy()  # a reader may reuse its buffer
            return frame, stamp
        if frame is None:
            return None, stamp
        if cam not in self._held:
            held = self._prev[cam] if cam in self._prev else frame.copy()
            held.setflags(write=False)
            self._held[cam] = held
        return self._held[cam], stamp


class Delay(CameraInjector):
    """Frames arrive `value` s late: the reader gets an older frame with its old stamp."""

    def __init__(self, fault: Fault, seed: Any = 0) -> None:
        super().__init__(fault, seed)
        self._buf: dict[str, deque[tuple[float, np.ndarray]]] = {}
        self._given: dict[str, float] = {}

    def _apply(self, cam, frame, stamp, t, active):
        buf = self._buf.setdefault(cam, deque())
        if frame is not None and (not buf or stamp > buf[-1][0]):
            buf.append((stamp, frame.copy()))  # a reader may reuse its buffer
        delay = float(self.fault.value)
        while len(buf) > 1 and buf[1][0] <= t - delay:
            buf.popleft()  # keep only the newest frame already old enough, and later ones
        if not active:
            if frame is not None:
                self._given[cam] = stamp
            return frame, stamp
        if buf and buf[0][0] <= t - delay:
            self._given[cam] = buf[0][0]
            return buf[0][1], buf[0][0]
        return None, self._given.get(cam, math.nan)


class Flicker(CameraInjector):
    """In alternate periods of `value` s the camera delivers empty frames (black RGB,
    depth with no readings), on time: the failure is in the content, not the timing."""

    def _apply(self, cam, frame, stamp, t, active):
        if not active or frame is None:
            return frame, stamp
        if int((t - self.fault.start) / float(self.fault.value)) % 2:
            return frame, stamp
        return np.zeros_like(frame), stamp


class Black(CameraInjector):
    def corrupt(self, frame):
        return np.zeros_like(frame)


class Noise(CameraInjector):
    """Additive Gaussian noise (sigma = value, metres) on the pixels that have a reading."""

    def corrupt(self, frame):
        reading = np.isfinite(frame) & (frame > 0)
        noise = self.rng.normal(0.0, float(self.fault.value), frame.shape).astype(frame.dtype)
        return np.where(reading, np.maximum(frame + noise, 0), frame).astype(frame.dtype)


class Holes(CameraInjector):
    """Zeroed rectangular patches (no reading) covering a share `value` of the image."""

    def corrupt(self, frame):
        h, w = frame.shape[:2]
        ph, pw = max(1, h // 6), max(1, w // 6)
        mask = np.zeros((h, w), dtype=bool)
        target = float(self.fault.value) * h * w
        for _ in range(400):
            if mask.sum() >= target:
                break
            y, x = int(self.rng.integers(0, h - ph + 1)), int(self.rng.integers(0, w - pw + 1))
            mask[y:y + ph, x:x + pw] = True
        frame[mask] = 0
        return frame


class NanPixels(CameraInjector):
    """NaN on a random share `value` of the pixels."""

    def corrupt(self, frame):
        frame[self.rng.random(frame.shape[:2]) < float(self.fault.value)] = np.nan
        return frame


class Range(CameraInjector):
    """Readings scaled by `value` (a unit mix-up, millimetres read as metres by default)."""

    def corrupt(self, frame):
        return frame * np.asarray(self.fault.value, dtype=frame.dtype)


_INJECTORS = {
    "drop": Drop, "freeze": Freeze, "delay": Delay, "flicker": Flicker, "black": Black,
    "noise": Noise, "holes": Holes, "nan": NanPixels, "range": Range,
}


def injector(fault: Fault, seed: Any = 0) -> CameraInjector:
    if fault.domain not in ("rgb", "depth"):
        raise ValueError(f"{fault.spec} is not a camera fault")
    return _INJECTORS[fault.kind](fault, seed)
