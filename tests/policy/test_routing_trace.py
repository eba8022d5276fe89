"""The routing trace: every Euler step and every draw, asked for, and the chunk unchanged."""

from __future__ import annotations

import numpy as np
import pytest

import policy
from tests.policy.conftest import make_obs, small_model


def _guide(p: policy.Policy) -> dict:
    H = p.horizon
    w = np.linspace(1.0, 0.0, H).astype(np.float32)
    return {"actions": np.tile(p.model.action_mean.numpy(), (H, 1)), "weights": w,
            "max_weight": 5.0}


@pytest.mark.parametrize("guided", [False, True])
@pytest.mark.parametrize("z_mod", [1, 0])
def test_trace_covers_every_step_and_draw(guided, z_mod):
    model = small_model(samples=3)
    plain, traced = policy.Policy(model), policy.Policy(model, trace_routing=True)
    obs, cfg = make_obs(model.cfg), model.cfg
    guide = _guide(plain) if guided else None
    a = plain.infer(obs, z_mod=z_mod, seed=4, guide=guide)
    b = traced.infer(obs, z_mod=z_mod, seed=4, guide=guide)
    assert "routing_trace" not in a and "trace_ms" not in a["timing"]  # not asked: not made
    np.testing.assert_array_equal(a["actions"], b["actions"])  # asking changes no chunk
    t = b["routing_trace"]
    K, S, k, L = cfg.euler_steps, 3, cfg.k_selected, cfg.num_action_tokens
    assert (t["z_mod"], t["steps"], t["samples"], t["num_action_tokens"]) == (z_mod, K, S, L)
    assert [x["layer"] for x in t["layers"]] == list(cfg.core_layers)
    for x, last in zip(t["layers"], b["routing"], strict=True):
        assert x["selected"].shape == x["experts"].shape == x["gate"].shape == (K, S, k)
        assert x["p"].shape == (K, S, L)
        assert np.all(np.diff(x["selected"], axis=-1) > 0)  # ascending token ids
        # the legacy report is the final step's first draw
        np.testing.assert_array_equal(x["selected"][-1, 0], last["selected"])
        np.testing.assert_array_equal(x["experts"][-1, 0], last["experts"])
        # the selector's decision: the selected tokens hold the k highest scores
        chosen = np.take_along_axis(x["p"], x["selected"].astype(np.int64), -1)
        for kk in range(K):
            for s in range(S):
                rest = np.setdiff1d(np.arange(L), x["selected"][kk, s])
                assert chosen[kk, s].min() >= x["p"][kk, s, rest].max()
        assert np.all((x["gate"] > 0) & (x["gate"] <= 1))
        if z_mod == 0:  # modality experts masked out
            assert x["experts"].max() < cfg.n_general
    # the draws differ (independent noises), so the steps and draws are really each one's
    p0 = t["layers"][0]["p"]
    assert not np.allclose(p0[:, 0], p0[:, 1]) and not np.allclose(p0[0], p0[-1])


def test_dense_policy_has_no_trace():
    model = small_model(dense=True, n_general=1, n_modality=0, uses_depth=False)
    out = policy.Policy(model, trace_routing=True).infer(make_obs(model.cfg), z_mod=0)
    assert out["routing"] == [] and "routing_trace" not in out


def test_load_passes_the_trace_switch():
    assert policy.load("core_tiny", trace_routing=True).trace_routing
    assert not policy.load("core_tiny").trace_routing
