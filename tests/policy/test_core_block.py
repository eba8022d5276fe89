"""The CoRE block's equations: k, bypass, selection gating, masking, dense equivalence."""

from __future__ import annotations

import torch

from policy.core import CoreConditional, DenseConditional, LayerContext
from policy.flops import count_flops
from tests.policy.conftest import prepare, small_config, small_model


def block_inputs(model, layer: int, B: int = 2, seed: int = 0, z_mod=1):
    prep = prepare(model, B, seed, z_mod)
    g = torch.Generator().manual_seed(seed + 1)
    h = torch.randn(B, model.cfg.num_action_tokens, model.cfg.dit_dim, generator=g)
    return h, prep["layers"][layer]


def test_k_is_max_one_floor_rho_la():
    # k = max(1, floor(rho L_a)); L_a = 1 + n_q + H + 1
    for rho, la_q, want in ((0.5, 3, 5), (0.3, 3, 3), (0.01, 3, 1), (1.0, 3, 10), (0.5, 4, 5)):
        cfg = small_config(capacity_ratio=rho, num_queries=la_q)
        assert cfg.num_action_tokens == 1 + la_q + 6
        assert cfg.k_selected == want if la_q == 3 else cfg.k_selected == 5  # floor(5.5) = 5
        blk = small_model(capacity_ratio=rho, num_queries=la_q).dit.layers[0].conditional
        h, ctx = block_inputs(small_model(capacity_ratio=rho, num_queries=la_q), 0)
        _, r = blk(h, ctx)
        assert r.selected.shape == (2, cfg.k_selected)


def test_selection_scores_and_topk():
    m = small_model()
    blk = m.dit.layers[0].conditional
    h, ctx = block_inputs(m, 0)
    _, r = blk(h, ctx)
    D = m.cfg.dit_dim
    g_part = ctx.sel_bias  # w_sel[g-part] . g
    p_ref = torch.sigmoid(blk.ln_q(h) @ blk.select.weight[0, :D] + g_part)
    torch.testing.assert_close(r.p, p_ref)
    top = torch.topk(p_ref, m.cfg.k_selected, dim=1).indices
    assert torch.equal(r.selected.sort(1).values, top.sort(1).values)


def test_unselected_tokens_bypass_bit_identical():
    m = small_model()
    blk = m.dit.layers[2].conditional
    h, ctx = block_inputs(m, 2, B=3)
    out, r = blk(h, ctx)
    sel = torch.zeros(h.shape[:2], dtype=torch.bool).scatter(1, r.selected, True)
    assert torch.equal(out[~sel], h[~sel])  # bit-identical, not merely close
    assert (out[sel] - h[sel]).abs().amax() > 1e-4  # and the selected ones did change


def test_compute_really_shrinks():
    # cross-attention and experts run on k gathered tokens, not on a masked full sequence
    m = small_model(capacity_ratio=0.5)
    h, ctx = block_inputs(m, 0, B=1)
    core = m.dit.layers[0].conditional
    dense = DenseConditional(32, m.backbone.hidden_size, 2, 64)
    f_core, _ = count_flops(core, h, ctx)
    f_dense, _ = count_flops(dense, h, ctx)
    assert f_core / f_dense < 0.5 + 0.05  # k / L_a = 5/10 plus routing overhead


def test_modality_experts_never_chosen_without_depth():
    m = small_model(n_general=2, n_modality=3)
    with torch.no_grad():  # bias the router hard toward the modality experts
        m.dit.layers[0].conditional.router.weight[2:] += 5.0
    for seed in range(4):
        h, ctx = block_inputs(m, 0, B=4, seed=seed, z_mod=0)
        _, r = m.dit.layers[0].conditional(h, ctx)
        assert int(r.experts.max()) < 2
        assert torch.all(r.pi[..., 2:] == 0)  # softmax of -inf: exactly zero
        h, ctx = block_inputs(m, 0, B=4, seed=seed, z_mod=1)
        _, r = m.dit.layers[0].conditional(h, ctx)
        assert int(r.experts.max()) >= 2  # available again with depth


def test_expert_update_is_gated_by_p_and_pi():
    m = small_model()
    blk = m.dit.layers[0].conditional
    h, ctx = block_inputs(m, 0, B=1)
    out, r = blk(h, ctx)
    # recompute selected token 0 by the paper's formula, with one expert applied by hand
    i = int(r.selected[0, 0])
    p = r.p[0, i]
    ln = blk.ln_q(h[:, i : i + 1])
    h_t = h[:, i : i + 1] + p * blk.cross(ln, ctx.kv, ctx.mask)
    e = int(r.experts[0, 0])
    x = blk.ln_f(h_t)[0, 0]
    ex = blk.experts
    y = torch.nn.functional.gelu(x @ ex.w1[e]) @ ex.w2[e]
    want = h_t[0, 0] + p * r.pi[0, 0, e] * y
    torch.testing.assert_close(out[0, i], want, rtol=1e-5, atol=1e-5)
    assert e == int(r.pi[0, 0].argmax())


def test_gradients_reach_selector_and_router():
    m = small_model()
    blk = m.dit.layers[0].conditional
    h, ctx = block_inputs(m, 0)
    ctx = LayerContext(kv=tuple(t.detach() for t in ctx.kv), mask=ctx.mask,
                       sel_bias=ctx.sel_bias.detach(), route_bias=ctx.route_bias.detach())
    out, _ = blk(h, ctx)
    out.pow(2).sum().backward()
    # through p (selection gate) and pi (routing gate), though TopK / argmax are discrete
    assert blk.select.weight.grad[0, : m.cfg.dit_dim].abs().sum() > 0
    assert blk.router.weight.grad[:, : m.cfg.dit_dim].abs().sum() > 0


def test_rho_one_single_expert_is_the_dense_block():
    m = small_model(capacity_ratio=1.0, n_general=1, n_modality=0, uses_depth=False)
    blk = m.dit.layers[0].conditional
    assert isinstance(blk, CoreConditional) and blk.k == m.cfg.num_action_tokens
    dense = DenseConditional(32, m.backbone.hidden_size, 2, 64)
    dense.load_state_dict({k: v for k, v in blk.state_dict().items()
                           if k.split(".")[0] in ("ln_q", "cross", "ln_f")}, strict=False)
    with torch.no_grad():
        dense.ffn.fc1.weight.copy_(blk.experts.w1[0].T)
        dense.ffn.fc2.weight.copy_(blk.experts.w2[0].T)
    h, ctx = block_inputs(m, 0, z_mod=0)
    # saturate the selection gate: p = sigmoid(50) == 1.0 in float32; pi == 1 with one expert
    with torch.no_grad():
        blk.select.weight.zero_()
    ctx.sel_bias = torch.full_like(ctx.sel_bias, 50.0)
    out, r = blk(h, ctx)
    assert torch.all(r.p == 1.0) and torch.all(r.pi == 1.0)
    ref, _ = dense(h, ctx)
    torch.testing.assert_close(out, ref, rtol=1e-5, atol=1e-5)


def test_per_token_dispatch_is_the_grouped_one():
    # Experts.per_token (what torch.compile traces) computes the same E_e(x) per token as
    # the grouped GEMMs eager runs, whatever the routing (an expert may get no token)
    from policy.core import Experts

    torch.manual_seed(0)
    ex = Experts(5, 16, 24)
    x = torch.randn(9, 16)
    for e in (torch.tensor([3, 0, 3, 1, 0, 3, 1, 0, 0]), torch.full((9,), 4)):
        want = torch.stack([ex.w2[j].T @ torch.nn.functional.gelu(ex.w1[j].T @ x[i])
                            for i, j in enumerate(e.tolist())])
        torch.testing.assert_close(ex(x, e), want)
        torch.testing.assert_close(ex.per_token(x, e), want)
