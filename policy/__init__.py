"""The CoRE-VLA policy (torch only; no MuJoCo, zenoh or rerun).

    import policy
    p = policy.load("core_tiny", seed=0)     # a config name (seeded random init) or a checkpoint
    out = p.infer(obs, z_mod=1, seed=0, guide=None)

See policy/README.md for the observation format, the routing report and the training API.
"""

from __future__ import annotations

from pathlib import Path

import torch

from policy.checkpoint import is_checkpoint, load_checkpoint, save_checkpoint
from policy.configs import PolicyConfig, available, load_config
from policy.convert import dense_to_core
from policy.errors import PolicyError
from policy.model import CoreVLA
from policy.params import count_params, meta_model
from policy.runtime import Policy

__all__ = ["CoreVLA", "Policy", "PolicyConfig", "PolicyError", "available", "build",
           "count_params", "dense_to_core", "load", "load_checkpoint", "load_config",
           "meta_model", "save_checkpoint"]


def build(config: str | PolicyConfig, seed: int = 0, overrides: dict | None = None) -> CoreVLA:
    """A model at a seeded random init (the global RNG is left as it was), with a
    pretrained image encoder's ImageNet weights where the config names one."""
    cfg = config if isinstance(config, PolicyConfig) else load_config(config, overrides)
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        model = CoreVLA(cfg)
    if cfg.image_encoder != "scratch":  # pretrained: its weights, not the seeded init
        model.backbone.encoder.load_pretrained()
    return model


def load(name_or_path: str | Path, seed: int = 0, overrides: dict | None = None,
         trace_routing: bool = False) -> Policy:
    """A config name (random init, identity stats around the ALOHA home pose) or a
    checkpoint; `trace_routing`: report every Euler step's and draw's routing too."""
    src = str(name_or_path)
    if is_checkpoint(src):
        model, meta = load_checkpoint(src)
        return Policy(model, name=Path(src).name, meta=meta, trace_routing=trace_routing)
    if Path(src).suffix in (".safetensors",):
        raise PolicyError(f"{src}: pass the checkpoint directory (with config.json), not the file")
    if ("/" in src or Path(src).exists()) and not src.endswith((".yaml", ".yml")):
        raise PolicyError(f"no checkpoint at {src}: expected config.json and model.safetensors")
    model = build(src, seed, overrides)
    return Policy(model, name=model.cfg.name, meta={"init": "random", "seed": seed},
                  trace_routing=trace_routing)
