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
"""

from __future__ import annotations

import numpy as np
import torch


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
