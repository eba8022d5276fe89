"""Auxiliary modality encoder: the paper's conv projector for depth (kernel = stride = patch).

Each camera's depth becomes two channels, metres scaled to [0, 1] and a validity map
(0 or NaN means no reading, so holes are seen as holes, not as "very near"), projected
patch-wise to the condition width, with camera and patch-position embeddings -> Z_mod.
"""

from __future__ import annotations

import torch
from torch import nn

from policy.configs import PolicyConfig
from policy.layers import patchify


def depth_channels(depth: torch.Tensor, max_m: float) -> torch.Tensor:
    """float metres [..., S, S] (0/NaN/inf = no reading) -> [..., 2, S, S]."""
    valid = torch.isfinite(depth) & (depth > 0)
    scaled = torch.where(valid, depth.clamp(0.0, max_m) / max_m, torch.zeros_like(depth))
    return torch.stack([scaled, valid.to(depth.dtype)], dim=-3)


class DepthEncoder(nn.Module):
    def __init__(self, cfg: PolicyConfig, cond_dim: int):
        super().__init__()
        n_patch = (cfg.image_size // cfg.depth_patch) ** 2
        self.max_m = cfg.depth_max_m
        self.proj = nn.Conv2d(2, cond_dim, cfg.depth_patch, stride=cfg.depth_patch)
        self.cam_embed = nn.Parameter(torch.randn(len(cfg.cameras), 1, cond_dim) * 0.02)
        self.patch_pos = nn.Parameter(torch.randn(n_patch, cond_dim) * 0.02)
        self.ln = nn.LayerNorm(cond_dim)

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        """depth [B, n_cam, S, S] metres -> Z_mod [B, n_cam * P, d_c]."""
        B, n_cam = depth.shape[:2]
        x = patchify(self.proj, depth_channels(depth.flatten(0, 1), self.max_m))
        x = x.unflatten(0, (B, n_cam))
        return self.ln(x + self.patch_pos + self.cam_embed).flatten(1, 2)
