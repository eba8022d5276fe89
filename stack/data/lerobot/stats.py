"""meta/stats.json's numbers: min, max, mean, std, count and quantiles, per feature.

Vectors per element; images per channel in [0, 1] (shape [3, 1, 1], as LeRobot keeps
them); depth over every pixel (shape [1, 1], millimetres). Images and depth are
sampled (at most `SAMPLE` frames per episode), as LeRobot samples them.
"""

from __future__ import annotations

import numpy as np

from stack.data.lerobot.layout import QUANTILES

SAMPLE = 100


def sample(n: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, SAMPLE)).round().astype(int))


def vector_stats(x: np.ndarray) -> dict[str, list]:
    """x [N, ...]: statistics over axis 0, per element."""
    shape = x.shape[1:] or (1,)
    return _stats(np.asarray(x, np.float64).reshape(len(x), -1), len(x), shape)


def image_stats(frames: np.ndarray) -> dict[str, list]:
    """uint8 frames [N, H, W, 3] -> per channel, scaled to [0, 1], shape [3, 1, 1]."""
    x = frames.reshape(-1, 3).astype(np.float32) / 255.0
    return _stats(x, len(frames), (3, 1, 1))


def depth_stats(depth: np.ndarray) -> dict[str, list]:
    """uint16 depth [N, H, W] (mm) -> over every pixel, shape [1, 1]."""
    return _stats(depth.reshape(-1, 1).astype(np.float32), len(depth), (1, 1))


def _stats(x: np.ndarray, count: int, shape: tuple[int, ...]) -> dict[str, list]:
    out = {
        "min": x.min(0),
        "max": x.max(0),
        "mean": x.mean(0, dtype=np.float64),
        "std": x.std(0, dtype=np.float64),
    }
    for q, v in zip(QUANTILES, np.quantile(x, QUANTILES, axis=0), strict=True):
        out[f"q{round(q * 100):02d}"] = v
    result: dict[str, list] = {k: np.asarray(v, np.float64).reshape(shape).tolist()
                               for k, v in out.items()}
    result["count"] = [int(count)]
    return result
