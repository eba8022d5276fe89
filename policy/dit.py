"""The Action DiT: velocity field over an action chunk, dense or with CoRE blocks.

Action-side tokens H^0 = [E_s(s_t); Q_act; E_a(x_tau, tau)] (L_a = 1 + n_q + H + 1);
the decoder D maps the final action tokens to the velocity.
"""

from __future__ import annotations

import dataclasses
import math

import torch
from torch import nn

from policy.configs import PolicyConfig
from policy.core import CoreConditional, DenseConditional, DiTLayer, LayerContext, Routing
from policy.layers import gelu


def time_features(tau: torch.Tensor, dim: int) -> torch.Tensor:
    """Sinusoidal features of flow time tau in [0, 1], [B] -> [B, dim]."""
    half = dim // 2
    freqs = torch.exp(-math.log(1000.0) * torch.arange(half, device=tau.device) / half)
    ang = 1000.0 * tau[:, None] * freqs[None]  # tau scaled as DiT timesteps (0..1000)
    return torch.cat([ang.sin(), ang.cos()], dim=-1)


def repeat_prep(prep: dict, n: int) -> dict:
    """A batch-1 condition (`ActionDiT.prepare`, plus any tensors the model adds) for n
    samples: views, no copies; the K/V cache is shared by every draw. Every tensor is
    expanded: in the dict, in its lists and tuples, and in each layer's context."""

    def rep(v):
        if isinstance(v, torch.Tensor):
            return v.expand(n, *v.shape[1:])
        if isinstance(v, (tuple, list)):
            return type(v)(rep(x) for x in v)
        if dataclasses.is_dataclass(v):
            return dataclasses.replace(
                v, **{f.name: rep(getattr(v, f.name)) for f in dataclasses.fields(v)}
            )
        return v

    return {k: rep(v) for k, v in prep.items()}


class ActionEncoder(nn.Module):
    """E_a(x_tau, tau): per-step action embedding + time embedding + step position."""

    def __init__(self, action_dim: int, horizon: int, dim: int):
        super().__init__()
        self.action = nn.Linear(action_dim, dim)
        self.time1 = nn.Linear(dim, dim)
        self.time2 = nn.Linear(dim, dim)
        self.pos = nn.Parameter(torch.randn(horizon, dim) * 0.02)
        self.dim = dim

    def forward(self, x: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        t = self.time2(gelu(self.time1(time_features(tau, self.dim))))
        return self.action(x) + self.pos + t[:, None, :]


class ActionDiT(nn.Module):
    def __init__(self, cfg: PolicyConfig, cond_dim: int):
        super().__init__()
        d = cfg.dit_dim
        self.cfg = cfg
        self.state = nn.Sequential(nn.Linear(cfg.state_dim, d), nn.GELU(), nn.Linear(d, d))
        self.queries = nn.Parameter(torch.randn(cfg.num_queries, d) * 0.02)
        self.action_in = ActionEncoder(cfg.action_dim, cfg.horizon, d)
        layers = []
        for i in range(cfg.dit_layers):
            if i in cfg.routed_layers:
                cond = CoreConditional(d, cond_dim, cfg.dit_heads, cfg.ffn_hidden,
                                       cfg.k_selected, cfg.n_general, cfg.n_modality)
            else:
                cond = DenseConditional(d, cond_dim, cfg.dit_heads, cfg.ffn_hidden)
            layers.append(DiTLayer(d, cfg.dit_heads, cond))
        self.layers = nn.ModuleList(layers)
        self.ln_out = nn.LayerNorm(d)
        self.decoder = nn.Linear(d, cfg.action_dim)  # D_theta

    def prepare(self, cond: torch.Tensor, key_valid: torch.Tensor, g: torch.Tensor,
                z_mod: torch.Tensor, state: torch.Tensor) -> dict:
        """Everything constant over the K Euler steps: K/V per layer, gate biases, E_s(s)."""
        mask = None if bool(key_valid.all()) else key_valid[:, None, None, :]
        ctxs = []
        for layer in self.layers:
            c = layer.conditional
            ctx = LayerContext(kv=c.cross.kv(cond), mask=mask)
            if isinstance(c, CoreConditional):
                ctx.sel_bias, ctx.route_bias = c.biases(g, z_mod)
            ctxs.append(ctx)
        B = cond.shape[0]
        prefix = torch.cat([self.state(state)[:, None], self.queries.expand(B, -1, -1)], dim=1)
        return {"layers": ctxs, "prefix": prefix}

    def forward(self, x: torch.Tensor, tau: torch.Tensor, prep: dict
                ) -> tuple[torch.Tensor, list[Routing]]:
        """Velocity v(x_tau, tau | s, C, g, z_mod): [B, H+1, A] -> [B, H+1, A]."""
        h = torch.cat([prep["prefix"], self.action_in(x, tau)], dim=1)
        routing = []
        for layer, ctx in zip(self.layers, prep["layers"], strict=True):
            h, r = layer(h, ctx)
            if r is not None:
                routing.append(r)
        h = h[:, -self.cfg.horizon:]
        return self.decoder(self.ln_out(h)), routing
