"""Training-time augmentations, seeded per step.

`random_shift` (DrQ / Diffusion Policy style): each sample's frames move by up to
`pixels` in x and y, edges replicated; RGB and depth of one camera move together so they
stay registered. It helps a small dataset generalize over small camera and object-pose
differences.

`state_noise`: Gaussian noise on the proprioceptive input only, the chunk's targets stay
clean. A behaviour-cloned policy that sees its exact joints learns to copy them (the
"copycat" shortcut): once closed loop drifts a little off the expert's path it holds
there, taking the drifted pose for an earlier phase. With a noisy state it has to place
itself from the cameras, and the clean targets pull it back to the path.

`sensor_holes`: a share of the samples get the deployed depth camera's holes (the twin's
`camera` noise model: out of range, edges, dark surfaces, speckle) punched into their
depth. Pseudo-depth has a value everywhere, while the camera reads nothing closer than its
near limit: on the wrist cameras that is the fingers and the cloth under them, most of the
frame (DESIGN.md section 13). Depth experts that never saw a hole are misled by them.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch

from twin.depth_noise import DepthNoise


def _shift(x: torch.Tensor, dy: int, dx: int) -> torch.Tensor:
    """x [S, S, ...] moved by (dy, dx): clamped indices replicate the edges, no padded copy."""
    S = x.shape[0]
    idx_y = (torch.arange(S) + dy).clamp(0, S - 1)
    idx_x = (torch.arange(S) + dx).clamp(0, S - 1)
    return x.index_select(0, idx_y).index_select(1, idx_x)


def random_shift(batch: dict, pixels: int, rng: np.random.Generator) -> dict:
    """A copy of `batch` (CPU tensors) with every sample's frames shifted at random."""
    if pixels <= 0:
        return batch
    cams = list(batch["images"])
    B = len(batch["state"])
    offsets = rng.integers(-pixels, pixels + 1, size=(B, len(cams), 2))
    images = {c: batch["images"][c].clone() for c in cams}
    depth = {c: v.clone() for c, v in batch.get("depth", {}).items()}
    for b in range(B):
        for j, c in enumerate(cams):
            dy, dx = (int(v) for v in offsets[b, j])
            images[c][b] = _shift(batch["images"][c][b], dy, dx)
            if c in depth:
                depth[c][b] = _shift(batch["depth"][c][b], dy, dx)
    out = {**batch, "images": images}
    if depth:
        out["depth"] = depth
    return out


def state_noise(batch: dict, std: float, rng: np.random.Generator) -> dict:
    """A copy of `batch` whose `state` has N(0, std^2) added (robot units: rad, gripper)."""
    if std <= 0:
        return batch
    state = batch["state"]
    noise = torch.from_numpy(rng.normal(0.0, std, size=tuple(state.shape)).astype(np.float32))
    return {**batch, "state": state + noise.to(state.dtype)}


def sensor_holes(
    batch: dict,
    share: float,
    rng: np.random.Generator,
    sensor_px: int = 224,
    sensor: DepthNoise | None = None,
) -> dict:
    """A copy of `batch` where each sample, with probability `share`, has the depth camera's
    no-reading mask (from its own depth and RGB) set to 0 in every camera's depth. The mask
    is found at the camera's own resolution `sensor_px` and brought down by nearest
    neighbour, as deployment letterboxes the camera's frame: an edge hole is a few of the
    camera's pixels, not of the policy's."""
    if share <= 0 or "depth" not in batch:
        return batch
    sensor = sensor or DepthNoise(model="camera")
    B = len(batch["state"])
    chosen = np.flatnonzero(rng.random(B) < share)
    depth = {c: v.clone() for c, v in batch["depth"].items()}
    for b in chosen:
        for c, d in depth.items():
            z, rgb = d[b].numpy(), batch["images"][c][b].numpy()
            size = z.shape[::-1]
            if z.shape[0] != sensor_px:
                z = cv2.resize(z, (sensor_px, sensor_px), interpolation=cv2.INTER_LINEAR)
                rgb = cv2.resize(rgb, (sensor_px, sensor_px), interpolation=cv2.INTER_LINEAR)
            holes = sensor.no_reading(z, rng, rgb).astype(np.uint8)
            holes = cv2.resize(holes, size, interpolation=cv2.INTER_NEAREST) > 0
            d[b][torch.from_numpy(holes)] = 0.0
    out = {**batch, "depth": depth}
    if "depth_valid" in batch:  # a sample left with no reading at all has no depth
        any_reading = torch.stack([(v != 0).flatten(1).any(1) for v in depth.values()]).any(0)
        out["depth_valid"] = batch["depth_valid"] & any_reading
    return out
