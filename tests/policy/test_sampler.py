"""Euler integration and the real-time-chunking guided sampler."""

from __future__ import annotations

import numpy as np
import torch

import policy
from policy.sampler import euler, guidance_weight, guided_euler
from tests.policy.conftest import make_obs, small_model


def point_mass_field(a: torch.Tensor):
    # the exact flow-matching field for data = a single chunk a: v = (a - x) / (1 - tau)
    def field(x, tau):
        return (a - x) / (1 - tau[:, None, None]), []

    return field


def test_euler_on_known_field_lands_on_the_data():
    a = torch.randn(2, 5, 3)
    x0 = torch.randn(2, 5, 3)
    for K in (1, 4, 7):
        x1, _ = euler(point_mass_field(a), x0, K)
        torch.testing.assert_close(x1, a)


def test_euler_steps_and_time_grid():
    seen = []

    def field(x, tau):
        seen.append(float(tau[0]))
        return torch.ones_like(x), []

    x1, _ = euler(field, torch.zeros(1, 2, 2), 4)
    assert seen == [0.0, 0.25, 0.5, 0.75]
    torch.testing.assert_close(x1, torch.ones(1, 2, 2))  # x1 = x0 + sum dt * 1


def test_guidance_weight_clip():
    assert guidance_weight(0.0, 5.0) == 5.0
    assert guidance_weight(0.5, 100.0) == (0.5 / (0.5 * 0.5))
    assert guidance_weight(0.75, 1.0) == 1.0


def test_guided_sampler_pulls_prefix_toward_guide():
    # on a field that ignores the guide, guidance alone must move the soft prefix toward it
    a = torch.zeros(1, 8, 2)
    target = torch.ones(1, 8, 2)
    w = torch.tensor([[1.0, 1.0, 0.8, 0.5, 0.2, 0.0, 0.0, 0.0]])
    x0 = torch.randn(1, 8, 2, generator=torch.Generator().manual_seed(0))

    def field(x, tau):
        return (a - x) * 0.9, []

    plain, _ = euler(field, x0, 4)
    guided, _ = guided_euler(field, x0, 4, target, w, max_weight=5.0)
    assert torch.equal(guided[:, :2], target[:, :2])  # the frozen prefix is exact
    d_plain = (plain[0, 2:5] - 1).abs().mean()
    d_guided = (guided[0, 2:5] - 1).abs().mean()
    assert d_guided < 0.7 * d_plain
    torch.testing.assert_close(guided[:, 5:], plain[:, 5:])  # weight 0: untouched


def test_policy_guide_freezes_prefix_and_changes_little_beyond():
    p = policy.Policy(small_model())
    obs = make_obs(p.config)
    prev = p.infer(obs, seed=0)["actions"]
    H = p.horizon
    w = np.zeros(H, np.float32)
    w[:2], w[2:4] = 1.0, [0.6, 0.3]
    out = p.infer(obs, seed=5, guide={"actions": prev, "weights": w, "max_weight": 5.0})
    # the executor relies on this: frozen steps equal the previous chunk (float32 round trip)
    np.testing.assert_allclose(out["actions"][:2], prev[:2], atol=1e-5)
    free = p.infer(obs, seed=5)["actions"]
    assert np.abs(out["actions"][2:4] - prev[2:4]).mean() < np.abs(free[2:4] - prev[2:4]).mean()
