"""Parameter counts without memory: paper-scale configs instantiated on torch's meta device."""

from __future__ import annotations

import torch

from policy.configs import PolicyConfig, load_config
from policy.model import CoreVLA


class _NoBackbone(torch.nn.Module):
    def __init__(self, hidden_size: int):
        super().__init__()
        self.hidden_size = hidden_size


def meta_model(config: str | PolicyConfig, backbone: bool = True) -> CoreVLA:
    """The model on the meta device (no memory). backbone=False leaves the VLM out (fast)."""
    cfg = config if isinstance(config, PolicyConfig) else load_config(config)
    with torch.device("meta"):
        if backbone:
            return CoreVLA(cfg)
        return CoreVLA(cfg, backbone=_NoBackbone(cross_dim(cfg)))


def cross_dim(cfg: PolicyConfig) -> int:
    """The condition width: tiny_vl's width, or the Qwen3-VL preset's text hidden size."""
    if cfg.backbone == "tiny_vl":
        return cfg.vl_dim
    from policy.qwen import PRESETS

    return PRESETS[cfg.qwen_preset]["text_config"]["hidden_size"]


def count_params(config: str | PolicyConfig, backbone: bool = True) -> dict[str, int]:
    """{"backbone", "depth_encoder", "action_dit", "experts", "total"} parameter counts."""
    m = meta_model(config, backbone)

    def n(mod) -> int:
        return sum(p.numel() for p in mod.parameters()) if mod is not None else 0

    experts = sum(n(layer.conditional.experts) for layer in m.dit.layers
                  if hasattr(layer.conditional, "experts"))
    return {"backbone": n(m.backbone), "depth_encoder": n(m.depth), "action_dit": n(m.dit),
            "experts": experts, "total": n(m)}
