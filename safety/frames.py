"""Cheap per-frame image measures (OpenCV): the monitors run them on every new frame.

All of them work on a regular subsample (a 56 x 56 grid), never the full frame, and
use OpenCV reductions rather than NumPy's (whose per-call overhead dominates at this
size), so that three RGB and three depth streams cost a fraction of a millisecond.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

THUMB = 56  # side of the grey thumbnail used for frame differences and sharpness


def rgb_thumb(rgb: np.ndarray) -> np.ndarray:
    """A small grey float32 copy (a regular subsample: identical frames stay identical)."""
    small = cv2.resize(rgb, (THUMB, THUMB), interpolation=cv2.INTER_NEAREST)
    return cv2.cvtColor(small, cv2.COLOR_RGB2GRAY).astype(np.float32)


def mean_abs_diff(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return float("inf")
    return float(cv2.norm(a, b, cv2.NORM_L1)) / a.size


def sharpness(thumb: np.ndarray) -> float:
    """Variance of the Laplacian: ~0 for a blank (capped, black, saturated) image."""
    _, std = cv2.meanStdDev(cv2.Laplacian(thumb, cv2.CV_32F))
    return float(std[0, 0]) ** 2


@dataclass(frozen=True)
class DepthStats:
    valid: float  # share of pixels with a reading in range
    out_of_range: float  # share of pixels with a reading outside [min, max]
    inf: float  # share of +-Inf pixels
    noise_m: float  # median |d - median3x3(d)| over valid pixels (NaN when too few)
    thumb: np.ndarray  # the subsample, in-range readings only (0 elsewhere)


def depth_stats(depth: np.ndarray, min_m: float, max_m: float, subsample: int) -> DepthStats:
    z = np.array(depth[::subsample, ::subsample], dtype=np.float32, order="C")
    n = z.size
    cv2.patchNaNs(z, 0.0)  # NaN: no reading
    infinite = np.isinf(z)
    n_inf = int(np.count_nonzero(infinite))
    if n_inf:
        z[infinite] = 0.0
    n_reading = cv2.countNonZero(z)  # readings are > 0 or wrongly negative; 0 = none
    in_range = cv2.inRange(z, min_m, max_m)  # 255 where valid
    n_valid = cv2.countNonZero(in_range)
    z[in_range == 0] = 0.0
    noise = float("nan")
    if n_valid >= 64:
        med = cv2.medianBlur(z, 3)
        both = (in_range > 0) & (med > 0)
        dev = cv2.absdiff(z, med)[both]
        if dev.size >= 64:
            noise = float(np.partition(dev, dev.size // 2)[dev.size // 2])
    return DepthStats(n_valid / n, (n_reading - n_valid) / n, n_inf / n, noise, z)
