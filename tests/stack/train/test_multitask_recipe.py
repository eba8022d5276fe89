"""The three multi-task recipes (configs/train/multitask/): the naive-depth model is what the
paper's rows 3-4 say, and the three compare at matched sizes on the same data treatment."""

from __future__ import annotations

import numpy as np
import torch

import policy
from stack.train.config import load_train_config
from stack.train.trainer import policy_config
from tests.policy.conftest import make_batch, make_obs

RECIPES = {"dense": "multitask/dense", "naive": "multitask/naive_depth",
           "core": "multitask/core_from_dense"}
# what the model and its stage may set; every other key (data, mixing, augmentation,
# action stream) must be the same in all three
MODEL_KEYS = {"policy", "policy_overrides", "init", "steps", "lr_action", "lr_backbone",
              "lr_base", "warmup_steps"}


def recipe(name: str):
    cfg, _ = load_train_config(RECIPES[name])
    return cfg, policy_config(cfg)


def test_naive_depth_reads_depth_through_general_experts_only_without_dropout():
    _, p = recipe("naive")
    _, core = recipe("core")
    assert p.uses_depth and not p.dense
    assert (p.n_general, p.n_modality, p.p_drop) == (core.n_general, 0, 0.0)
    assert p.core_layers == core.core_layers and p.routing_condition == "text"
    model = policy.build(p, seed=0)
    for i in p.core_layers:  # no modality experts hiding in the stacked weights
        assert model.dit.layers[i].conditional.experts.w1.shape[0] == p.n_general
    # no modality dropout: every frame with depth trains with it (p_drop 0.2 would drop
    # some of 32 samples but with probability 0.8 ** 32 < 0.001)
    _, info = model.loss(make_batch(p, 32), torch.Generator().manual_seed(0))
    assert float(info["z_mod_rate"]) == 1.0
    pol = policy.Policy(model)
    obs = make_obs(p, prompt="pick the cucumber and the eggplant")
    a = pol.infer(obs, z_mod=1, seed=1)["actions"]
    b = pol.infer(dict(obs, depth={c: d * 0.5 for c, d in obs["depth"].items()}), z_mod=1,
                  seed=1)["actions"]
    assert np.abs(a - b).max() > 1e-4  # z_mod = 1 reads depth
    no = pol.infer({k: v for k, v in obs.items() if k != "depth"}, z_mod=0, seed=1)["actions"]
    nan = {c: np.full_like(d, np.nan) for c, d in obs["depth"].items()}
    assert np.array_equal(no, pol.infer(dict(obs, depth=nan), z_mod=0, seed=1)["actions"])
    assert not np.array_equal(no, a)  # z_mod = 0 runs without the depth tokens


def test_the_three_recipes_match_in_size_data_and_budget():
    (td, d), (tn, n), (tc, c) = recipe("dense"), recipe("naive"), recipe("core")
    assert d.dense and not d.uses_depth and d.n_modality == 0
    assert (c.n_general, c.n_modality, c.p_drop, c.uses_depth) == (4, 2, 0.2, True)
    for key in ("cameras", "image_size", "vl_dim", "vl_layers", "dit_dim", "dit_layers",
                "ffn_hidden", "num_queries", "horizon", "samples"):
        assert getattr(d, key) == getattr(n, key) == getattr(c, key), key
    assert (td.steps * td.batch, td.init) == (tn.steps * tn.batch, tn.init) == (320_000, "random")
    assert tc.init == "runs/train/multitask/dense/final" and tc.steps * tc.batch == 160_000
    for key, value in vars(td).items():
        if key not in MODEL_KEYS:
            assert getattr(tn, key) == getattr(tc, key) == value, key
    assert td.mix_power == 0.5
    # equal active parameters: every expert is the dense FFN, and conversion copies it
    dense = policy.build(d, seed=0)
    converted = policy.dense_to_core(dense, c, seed=0)
    for i in c.core_layers:
        ffn = dense.dit.layers[i].conditional.ffn
        for model, cfg in ((converted, c), (policy.build(n, seed=0), n)):
            ex = model.dit.layers[i].conditional.experts
            assert ex.w1.shape == (cfg.n_experts, *ffn.fc1.weight.T.shape)
            assert ex.w2.shape == (cfg.n_experts, *ffn.fc2.weight.T.shape)
        ex = converted.dit.layers[i].conditional.experts
        assert all(torch.equal(ex.w1[e], ffn.fc1.weight.T) for e in range(c.n_general))
