"""Condition sequence C(z_mod), depth independence, mixed batches, determinism."""

from __future__ import annotations

import numpy as np
import torch

import policy
from tests.policy.conftest import make_batch, make_obs, prepare, small_config, small_model


def test_condition_is_depth_then_vl_only_with_z_mod():
    m = small_model()
    n_depth = len(m.cfg.cameras) * (m.cfg.image_size // m.cfg.depth_patch) ** 2
    with torch.no_grad():
        p1, p0 = prepare(m, 1, z_mod=1), prepare(m, 1, z_mod=0)
    L1, L0 = p1["layers"][0].kv[0].shape[2], p0["layers"][0].kv[0].shape[2]
    assert n_depth == L1 - L0  # [Z_mod; Z_vl] vs Z_vl


def test_z_mod_zero_chunk_is_independent_of_depth():
    p = policy.Policy(small_model())
    obs = make_obs(p.config)
    a = p.infer(obs, z_mod=0, seed=3)
    obs2 = dict(obs, depth={c: np.full_like(d, np.nan) for c, d in obs["depth"].items()})
    b = p.infer(obs2, z_mod=0, seed=3)
    c = p.infer({k: v for k, v in obs.items() if k != "depth"}, z_mod=0, seed=3)
    assert np.array_equal(a["actions"], b["actions"]) and np.array_equal(a["actions"], c["actions"])
    for r in a["routing"]:
        assert np.all(r["experts"] < r["n_general"])


def test_z_mod_one_chunk_depends_on_depth():
    p = policy.Policy(small_model())
    obs = make_obs(p.config)
    a = p.infer(obs, z_mod=1, seed=3)["actions"]
    obs2 = dict(obs, depth={c: d * 0.5 for c, d in obs["depth"].items()})
    b = p.infer(obs2, z_mod=1, seed=3)["actions"]
    assert np.abs(a - b).max() > 1e-4


def test_mixed_z_mod_batch_equals_per_sample():
    m = small_model()
    cfg = m.cfg
    b = make_batch(cfg, 4, seed=5)
    b["prompt"] = ["fold the cloth", "pick it", "place the cucumber on the plate", "fold"]
    images = torch.stack([b["images"][c] for c in cfg.cameras], 1)
    depth = torch.stack([b["depth"][c] for c in cfg.cameras], 1)
    z = torch.tensor([1, 0, 1, 0])
    x = torch.randn(4, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(0))
    tau = torch.tensor([0.1, 0.4, 0.7, 0.9])
    with torch.no_grad():
        prep = m.prepare(images, b["state"], z, depth, prompts=b["prompt"])
        v_all, r_all = m.dit(x, tau, prep)
        for i in range(4):
            one = slice(i, i + 1)
            # alone, a z_mod = 0 sample has no depth at all: its depth tokens are removed
            prep_i = m.prepare(images[one], b["state"][one], z[one],
                               depth[one] if z[i] else None, prompts=b["prompt"][one])
            v_i, r_i = m.dit(x[one], tau[one], prep_i)
            torch.testing.assert_close(v_all[one], v_i, rtol=1e-5, atol=1e-5)
            for ra, ri in zip(r_all, r_i, strict=True):
                assert torch.equal(ra.experts[i], ri.experts[0])
                assert torch.equal(ra.selected[i], ri.selected[0])


def test_seeded_determinism():
    a, b = policy.Policy(small_model(seed=1)), policy.Policy(small_model(seed=1))
    obs = make_obs(a.config)
    x, y = a.infer(obs, seed=7), b.infer(obs, seed=7)
    assert np.array_equal(x["actions"], y["actions"])
    assert all(np.array_equal(r["selected"], s["selected"])
               for r, s in zip(x["routing"], y["routing"], strict=True))
    assert not np.array_equal(x["actions"], a.infer(obs, seed=8)["actions"])
    c = policy.Policy(small_model(seed=2))
    assert not np.array_equal(x["actions"], c.infer(obs, seed=7)["actions"])


def test_intent_pools_text_tokens_only():
    m = small_model()
    cfg = small_config()
    images = torch.randint(0, 256, (2, 3, cfg.image_size, cfg.image_size, 3), dtype=torch.uint8)
    with torch.no_grad():
        vl = m.backbone(images, ["fold the cloth", "pick the cucumber and place it"])
        g = m.intent(vl)
        n_img = len(cfg.cameras) * (cfg.image_size // cfg.patch_size) ** 2
        for b, n_words in ((0, 3), (1, 6)):
            want = vl.tokens[b, n_img : n_img + 1 + n_words].mean(0)  # BOS + words
            torch.testing.assert_close(g[b], want)
    # the text tokens are grounded in the image: change the image, the text tokens change
    with torch.no_grad():
        vl2 = m.backbone(255 - images, ["fold the cloth", "pick the cucumber and place it"])
    assert (vl2.tokens[:, n_img:] - vl.tokens[:, n_img:]).abs().max() > 1e-3


def test_patch_projection_is_the_kernel_equals_stride_convolution():
    from policy.layers import patchify

    conv = torch.nn.Conv2d(2, 8, 4, stride=4)
    x = torch.randn(3, 2, 18, 18)  # 18 px: a 2-px remainder the conv drops as well
    ref = conv(x).flatten(2).transpose(1, 2)
    assert torch.allclose(patchify(conv, x), ref, atol=1e-5)
