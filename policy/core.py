"""The conditional part of an Action-DiT layer: dense, or a CoRE block.

A DiT layer is self-attention over the action-side tokens followed by a conditional
block (cross-attention to the condition sequence C, then an FFN). CoRE replaces the
conditional block (paper, Appendix "Formal derivation"):

    p_i   = sigmoid(w_sel^T [LN(h_i); g]),  S = TopK(p, k = max(1, floor(rho L_a)))
    h~_i  = h_i + p_i CrossAttn(LN(h_i), C)                       i in S
    r_i,e = w_e^T [LN(h~_i); g],  masked to -inf for modality experts when z_mod = 0
    e_i   = argmax_e r_i,e,  pi_i = softmax(r_i)_e_i
    h_i'  = h~_i + p_i pi_i E_e_i(LN(h~_i))                        i in S
    h_i'  = h_i                                                    i not in S

Only the k selected tokens are gathered and computed (the compute really shrinks);
they are scattered back, so unselected tokens come out bit-identical. The g-halves of
w_sel and w_e are constant over a chunk, so they (and the availability mask) are folded
into per-sample biases once per chunk (`LayerContext`).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from policy.layers import CrossAttention, FeedForward, SelfAttention, gelu


@dataclass
class LayerContext:
    """What one layer needs from the condition, computed once per chunk."""

    kv: tuple[torch.Tensor, torch.Tensor]  # cross-attention keys/values [B, heads, L_c, dh]
    mask: torch.Tensor | None  # [B, 1, 1, L_c] True = attend; None when nothing is masked
    sel_bias: torch.Tensor | None = None  # [B, 1] = w_sel[g-part] . g
    route_bias: torch.Tensor | None = None  # [B, 1, E] = W_e[g-part] g, -inf where unavailable


@dataclass
class Routing:
    """One CoRE layer's decisions (tensors; the losses and the routing report read them)."""

    p: torch.Tensor  # [B, L_a] selection scores
    selected: torch.Tensor  # [B, k] token indices
    pi: torch.Tensor  # [B, k, E] routing probabilities over experts
    experts: torch.Tensor  # [B, k] chosen expert per selected token


class Experts(nn.Module):
    """E stacked FFN experts (bias-free, like the DiT's FFN); top-1 dispatch in fixed ops.

    Tokens are sorted by expert and run through `grouped_mm` (one GEMM per non-empty
    group inside one op), so the cost follows the tokens actually dispatched, with no
    Python loop over experts and no host sync: shapes are static whatever the routing.
    """

    def __init__(self, n: int, dim: int, hidden: int):
        super().__init__()
        self.w1 = nn.Parameter(torch.empty(n, dim, hidden))
        self.w2 = nn.Parameter(torch.empty(n, hidden, dim))
        self.register_buffer("ids", torch.arange(n), persistent=False)
        # row offsets inside one expert's block of the stacked weights (per_token)
        self.register_buffer("rows_in", torch.arange(dim), persistent=False)
        self.register_buffer("rows_hidden", torch.arange(hidden), persistent=False)
        for w in (self.w1, self.w2):  # nn.Linear's default init, per expert
            nn.init.uniform_(w, -(w.shape[1] ** -0.5), w.shape[1] ** -0.5)

    def forward(self, x: torch.Tensor, e: torch.Tensor) -> torch.Tensor:
        """x [N, dim] LN'd tokens, e [N] their experts -> E_e(x) [N, dim]."""
        if torch.compiler.is_compiling():
            return self.per_token(x, e)
        e_sorted, order = torch.sort(e, stable=True)
        offs = torch.searchsorted(e_sorted, self.ids, right=True, out_int32=True)
        h = gelu(F.grouped_mm(x[order], self.w1, offs=offs))
        y = F.grouped_mm(h, self.w2, offs=offs)
        return torch.empty_like(y).index_copy_(0, order, y)

    def per_token(self, x: torch.Tensor, e: torch.Tensor) -> torch.Tensor:
        """The same FFNs as weighted sums of each token's expert rows (embedding bags).

        Traceable by torch.compile (grouped_mm's CPU fake kernel wants bf16) and copies no
        weights, but it reads one expert's weights per token where grouped_mm reads each
        used expert once, so eager runs grouped_mm."""
        E, D, H = self.w1.shape
        rows = torch.add(self.rows_in, e[:, None], alpha=D)  # token i: rows e_i*D ... +D-1
        h = gelu(F.embedding_bag(rows, self.w1.view(E * D, H), mode="sum", per_sample_weights=x))
        rows = torch.add(self.rows_hidden, e[:, None], alpha=H)
        return F.embedding_bag(rows, self.w2.view(E * H, D), mode="sum", per_sample_weights=h)

    def load_ffn(self, ffn: FeedForward, ids: range) -> None:
        """Copy a dense FFN into experts `ids` (the dense -> CoRE conversion)."""
        with torch.no_grad():
            for i in ids:
                self.w1[i].copy_(ffn.fc1.weight.T)
                self.w2[i].copy_(ffn.fc2.weight.T)


class DenseConditional(nn.Module):
    """Cross-attention and one FFN for every action token: the ablation baseline."""

    def __init__(self, dim: int, cond_dim: int, heads: int, hidden: int):
        super().__init__()
        self.ln_q = nn.LayerNorm(dim)
        self.cross = CrossAttention(dim, cond_dim, heads)
        self.ln_f = nn.LayerNorm(dim)
        self.ffn = FeedForward(dim, hidden, bias=False)  # bias-free: experts copy it exactly

    def forward(self, h: torch.Tensor, ctx: LayerContext) -> tuple[torch.Tensor, None]:
        h = h + self.cross(self.ln_q(h), ctx.kv, ctx.mask)
        return h + self.ffn(self.ln_f(h)), None


class CoreConditional(nn.Module):
    """The CoRE block: intent-conditioned token selection and modality-aware experts."""

    def __init__(self, dim: int, cond_dim: int, heads: int, hidden: int, k: int,
                 n_general: int, n_modality: int):
        super().__init__()
        self.k = k
        self.n_general, self.n_modality = n_general, n_modality
        self.ln_q = nn.LayerNorm(dim)
        self.select = nn.Linear(dim + cond_dim, 1, bias=False)  # w_sel over [LN(h); g]
        self.cross = CrossAttention(dim, cond_dim, heads)
        self.ln_f = nn.LayerNorm(dim)
        self.router = nn.Linear(dim + cond_dim, n_general + n_modality, bias=False)  # w_e
        self.experts = Experts(n_general + n_modality, dim, hidden)
        self.dim = dim

    def availability(self, z_mod: torch.Tensor) -> torch.Tensor:
        """M_e(z_mod) [B, E]: general experts always, modality experts only when z_mod = 1."""
        B = z_mod.shape[0]
        gen = torch.ones(B, self.n_general, dtype=torch.bool, device=z_mod.device)
        mod = z_mod.bool()[:, None].expand(B, self.n_modality)
        return torch.cat([gen, mod], dim=1)

    def biases(self, g: torch.Tensor, z_mod: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        d = self.dim
        sel = g @ self.select.weight[:, d:].T  # [B, 1]
        route = g @ self.router.weight[:, d:].T  # [B, E]
        route = route.masked_fill(~self.availability(z_mod), float("-inf"))
        return sel, route[:, None, :]

    def forward(self, h: torch.Tensor, ctx: LayerContext) -> tuple[torch.Tensor, Routing]:
        B, L, D = h.shape
        ln = self.ln_q(h)
        p = torch.sigmoid(torch.matmul(ln, self.select.weight[0, :D]) + ctx.sel_bias)
        p_sel, idx = torch.topk(p, self.k, dim=1)
        at = idx[..., None].expand(B, self.k, D)
        h_sel, ln_sel = torch.gather(h, 1, at), torch.gather(ln, 1, at)
        h_t = torch.addcmul(h_sel, p_sel[..., None], self.cross(ln_sel, ctx.kv, ctx.mask))
        ln_t = self.ln_f(h_t)
        logits = F.linear(ln_t, self.router.weight[:, :D]) + ctx.route_bias
        pi = torch.softmax(logits, dim=-1)
        pi_e, e = pi.max(dim=-1)
        y = self.experts(ln_t.reshape(B * self.k, D), e.reshape(-1)).view(B, self.k, D)
        h_new = torch.addcmul(h_t, (p_sel * pi_e)[..., None], y)
        return h.scatter(1, at, h_new), Routing(p, idx, pi, e)


class DiTLayer(nn.Module):
    """Self-attention over the action-side tokens, then the conditional block."""

    def __init__(self, dim: int, heads: int, conditional: nn.Module):
        super().__init__()
        self.ln = nn.LayerNorm(dim)
        self.attn = SelfAttention(dim, heads)
        self.conditional = conditional

    def forward(self, h: torch.Tensor, ctx: LayerContext):
        h = h + self.attn(self.ln(h))
        return self.conditional(h, ctx)
