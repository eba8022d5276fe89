"""Training objective: flow-matching target, L_sel and L_moe by hand, dropout, overfit."""

from __future__ import annotations

import torch

from policy.losses import load_balance_loss, selection_loss
from policy.model import modality_dropout
from tests.policy.conftest import make_batch, small_model


def test_flow_matching_interpolant_and_target(monkeypatch):
    # x_tau = (1 - tau) eps + tau a, target a - eps: capture what the DiT is given
    m = small_model()
    b = make_batch(m.cfg, 3)
    seen = {}
    real = m.dit.forward

    def spy(x, tau, prep):
        seen["x"], seen["tau"] = x, tau
        v, r = real(x, tau, prep)
        seen["v"] = v
        return v, r

    monkeypatch.setattr(m.dit, "forward", spy)
    gen = torch.Generator().manual_seed(11)
    _, info = m.loss(b, gen)
    # replay the generator in the documented order: dropout, eps, tau
    g2 = torch.Generator().manual_seed(11)
    torch.rand(3, generator=g2)
    a = m.norm_actions(b["actions"])
    eps = torch.randn(a.shape, generator=g2)
    tau = torch.rand(3, generator=g2)
    torch.testing.assert_close(seen["tau"], tau)
    torch.testing.assert_close(seen["x"], (1 - tau[:, None, None]) * eps + tau[:, None, None] * a)
    fm = ((seen["v"] - (a - eps)) ** 2).mean()
    torch.testing.assert_close(info["fm"], fm.detach())


def test_selection_loss_by_hand():
    p = torch.tensor([[0.9, 0.1, 0.5, 0.7], [0.2, 0.2, 0.2, 0.2]])
    # sample means 0.55 and 0.2; rho 0.5 -> (0.05^2 + 0.3^2) / 2
    torch.testing.assert_close(selection_loss(p, 0.5), torch.tensor((0.0025 + 0.09) / 2))


def test_load_balance_by_hand_over_available_experts():
    # 1 sample, 2 selected tokens, 3 experts (2 general + 1 modality)
    pi = torch.tensor([[[0.6, 0.3, 0.1], [0.2, 0.7, 0.1]]])
    e = torch.tensor([[0, 1]])
    avail = torch.tensor([[True, True, True]])
    # P = [0.4, 0.5, 0.1], F = [0.5, 0.5, 0] -> 3 * (0.2 + 0.25) = 1.35
    loss, frac = load_balance_loss(pi, e, avail)
    torch.testing.assert_close(loss, torch.tensor(1.35))
    torch.testing.assert_close(frac, torch.tensor([0.5, 0.5, 0.0]))
    # modality expert unavailable: |E_avail| = 2, pi over the two general experts
    pi0 = torch.tensor([[[0.6, 0.4, 0.0], [0.2, 0.8, 0.0]]])
    loss0, _ = load_balance_loss(pi0, e, torch.tensor([[True, True, False]]))
    # P = [0.4, 0.6], F = [0.5, 0.5] -> 2 * (0.2 + 0.3) = 1.0
    torch.testing.assert_close(loss0, torch.tensor(1.0))
    # a mixed batch is the token-weighted mean of the two regimes
    mixed, _ = load_balance_loss(torch.cat([pi, pi0]), torch.cat([e, e]),
                                 torch.tensor([[True, True, True], [True, True, False]]))
    torch.testing.assert_close(mixed, torch.tensor((1.35 + 1.0) / 2))


def test_total_loss_composition_and_gradients():
    m = small_model()
    total, info = m.loss(make_batch(m.cfg, 4), torch.Generator().manual_seed(0))
    cfg = m.cfg
    want = info["fm"] + cfg.lambda_sel * info["sel"] + cfg.lambda_moe * info["moe"]
    torch.testing.assert_close(total.detach(), want)
    assert info["expert_util"].shape == (len(cfg.core_layers), cfg.n_experts)
    torch.testing.assert_close(info["expert_util"].sum(1), torch.ones(len(cfg.core_layers)))
    total.backward()
    blk = m.dit.layers[cfg.core_layers[0]].conditional
    assert blk.select.weight.grad.abs().sum() > 0 and blk.router.weight.grad.abs().sum() > 0
    assert m.depth.proj.weight.grad.abs().sum() > 0  # depth reaches the loss when z_mod = 1


def test_modality_dropout_rate():
    avail = torch.ones(20000, dtype=torch.bool)
    z = modality_dropout(avail, 0.3, torch.Generator().manual_seed(0))
    assert abs(float(z.float().mean()) - 0.7) < 0.015  # z_mod ~ Bernoulli(1 - p_drop)
    avail[::2] = False  # samples recorded without depth are never z_mod = 1
    assert int(modality_dropout(avail, 0.3)[::2].sum()) == 0
    m = small_model(p_drop=0.0)
    b = make_batch(m.cfg, 2)
    b["depth_valid"] = torch.tensor([True, False])
    assert float(m.loss(b, torch.Generator().manual_seed(0))[1]["z_mod_rate"]) == 0.5


def test_short_overfit_drives_fm_loss_down():
    torch.manual_seed(0)
    m = small_model(seed=0, p_drop=0.0)
    b = make_batch(m.cfg, 4, seed=1)
    opt = torch.optim.AdamW(m.parameters(), lr=3e-3)
    losses = []
    for _ in range(80):
        # the same noise and flow times every step: memorizing one batch must be possible
        loss, info = m.loss(b, torch.Generator().manual_seed(0))
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(info["fm"]))
    first, last = sum(losses[:5]) / 5, sum(losses[-5:]) / 5
    assert last < first / 10, (first, last)
