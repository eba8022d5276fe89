"""Small models and observations for the policy tests (seconds, not minutes)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import policy

SMALL = {"image_size": 32, "patch_size": 16, "depth_patch": 16, "vl_dim": 32, "vl_layers": 1,
         "vl_heads": 2, "dit_dim": 32, "dit_heads": 2, "ffn_hidden": 64, "dit_layers": 3,
         "core_layers": [0, 2], "num_queries": 3, "horizon": 6, "max_text_tokens": 8}


def small_config(**over):
    return policy.load_config("core_tiny", {**SMALL, **over})


def small_model(seed: int = 0, **over) -> policy.CoreVLA:
    return policy.build(small_config(**over), seed=seed)


def make_obs(cfg, seed: int = 0, prompt: str = "fold the cloth") -> dict:
    rng = np.random.default_rng(seed)
    S = cfg.image_size
    return {"images": {c: rng.integers(0, 256, (S, S, 3), dtype=np.uint8) for c in cfg.cameras},
            "depth": {c: rng.uniform(0.3, 1.5, (S, S)).astype(np.float32) for c in cfg.cameras},
            "state": rng.normal(0, 0.1, cfg.state_dim).astype(np.float32), "prompt": prompt}


def make_batch(cfg, B: int, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    S = cfg.image_size
    return {"images": {c: torch.randint(0, 256, (B, S, S, 3), generator=g, dtype=torch.uint8)
                       for c in cfg.cameras},
            "depth": {c: 0.3 + torch.rand(B, S, S, generator=g) for c in cfg.cameras},
            "depth_valid": torch.ones(B, dtype=torch.bool),
            "state": torch.randn(B, cfg.state_dim, generator=g) * 0.1,
            "actions": torch.randn(B, cfg.horizon, cfg.action_dim, generator=g) * 0.3,
            "prompt": ["fold the cloth"] * B}


def prepare(model, B: int = 1, seed: int = 0, z_mod=1, depth_scale: float = 1.0):
    """A prepared condition for `model.dit` from random inputs."""
    cfg = model.cfg
    b = make_batch(cfg, B, seed)
    images = torch.stack([b["images"][c] for c in cfg.cameras], 1)
    depth = torch.stack([b["depth"][c] for c in cfg.cameras], 1) * depth_scale
    z = torch.as_tensor(z_mod).expand(B) if not torch.is_tensor(z_mod) else z_mod
    return model.prepare(images, b["state"], z.long(), depth, prompts=b["prompt"])


@pytest.fixture(autouse=True)
def one_thread():
    # the shared 2-core machine is loaded: one intra-op thread avoids spin-wait stalls
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture
def small():
    return small_model()
