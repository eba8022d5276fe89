"""Camera frames as a policy takes them: square, at the policy's resolution (OpenCV)."""

from __future__ import annotations

import cv2
import numpy as np


def letterbox(img: np.ndarray, size: int, *, depth: bool = False) -> np.ndarray:
    """Resize keeping the aspect ratio, pad to size x size (black RGB, 0 = no depth reading)."""
    h, w = img.shape[:2]
    if (h, w) == (size, size):
        return img
    scale = size / max(h, w)
    nh, nw = max(1, round(h * scale)), max(1, round(w * scale))
    # Depth must not be averaged across edges (it would invent surfaces): nearest neighbour.
    interp = cv2.INTER_NEAREST if depth else (cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
    resized = cv2.resize(img, (nw, nh), interpolation=interp)
    out = np.zeros((size, size) + img.shape[2:], dtype=img.dtype)
    top, left = (size - nh) // 2, (size - nw) // 2
    out[top : top + nh, left : left + nw] = resized
    return out


def policy_observation(obs: dict, size: int | None, cameras: tuple[str, ...] | None) -> dict:
    """Resize an observation dict (DESIGN.md section 4) for a policy; size None keeps frames."""
    keep = set(cameras) if cameras else None
    images = {c: f for c, f in obs["images"].items() if keep is None or c in keep}
    depth = {c: f for c, f in obs.get("depth", {}).items() if keep is None or c in keep}
    if size is not None:
        images = {c: letterbox(f, size) for c, f in images.items()}
        depth = {c: letterbox(f, size, depth=True) for c, f in depth.items()}
    return {"images": images, "depth": depth, "state": obs["state"], "prompt": obs["prompt"]}
