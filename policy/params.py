"""Parameter counts without memory: paper-scale configs instantiated on torch's meta device."""

from __future__ import annotations

import torch

from policy.configs import PolicyConfig, load_config
from policy.model import CoreVLA


def meta_model(config: str | PolicyConfig) -> CoreVLA:
    cfg = config if isinstance(config, PolicyConfig) else load_config(config)
    with torch.device("meta"):
        return CoreVLA(cfg)


def count_params(config: str | PolicyConfig) -> dict[str, int]:
    """{"backbone", "depth_encoder", "action_dit", "experts", "total"} parameter counts."""
    m = meta_model(config)

    def n(mod) -> int:
        return sum(p.numel() for p in mod.parameters()) if mod is not None else 0

    experts = sum(n(layer.conditional.experts) for layer in m.dit.layers
                  if hasattr(layer.conditional, "experts"))
    return {"backbone": n(m.backbone), "depth_encoder": n(m.depth), "action_dit": n(m.dit),
            "experts": experts, "total": n(m)}
