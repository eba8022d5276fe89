"""CoRE-VLA: backbone + depth encoder + Action DiT, the flow-matching loss and sampling.

Everything inside works in normalized units; the stats (buffers, saved with the
weights) convert state and actions from and to robot units at the edges.
"""

from __future__ import annotations

import torch
from torch import nn

from policy.backbone import TinyVL, VLOutput
from policy.configs import PolicyConfig
from policy.core import Routing
from policy.depth import DepthEncoder
from policy.dit import ActionDiT, repeat_prep
from policy.losses import load_balance_loss, selection_loss
from policy.sampler import euler, guided_euler

# ALOHA home pose (joint radians, grippers [0, 1]) and a spread that puts an untrained
# model's chunks in the right ballpark: identity stats for a random init.
ALOHA_HOME = (0.0, -0.96, 1.16, 0.0, -0.3, 0.0, 0.5) * 2
ALOHA_SCALE = (0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.25) * 2


def build_backbone(cfg: PolicyConfig) -> nn.Module:
    if cfg.backbone == "tiny_vl":
        return TinyVL(cfg)
    from policy.qwen import QwenVLBackbone

    return QwenVLBackbone.from_config(cfg)


def _default_stats(dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    if dim == len(ALOHA_HOME):
        return torch.tensor(ALOHA_HOME), torch.tensor(ALOHA_SCALE)
    return torch.zeros(dim), torch.ones(dim)


def modality_dropout(avail: torch.Tensor, p_drop: float,
                     generator: torch.Generator | None = None) -> torch.Tensor:
    """z_mod ~ Bernoulli(1 - p_drop), and 0 wherever the sample has no depth at all."""
    keep = torch.rand(avail.shape, generator=generator, device=avail.device) >= p_drop
    return (avail.bool() & keep).long()


class CoreVLA(nn.Module):
    def __init__(self, cfg: PolicyConfig, backbone: nn.Module | None = None):
        super().__init__()
        self.cfg = cfg
        self.backbone = backbone if backbone is not None else build_backbone(cfg)
        dc = self.backbone.hidden_size
        self.depth = DepthEncoder(cfg, dc) if cfg.uses_depth else None
        self.dit = ActionDiT(cfg, dc)
        for key, dim in (("state", cfg.state_dim), ("action", cfg.action_dim)):
            mean, std = _default_stats(dim)
            self.register_buffer(f"{key}_mean", mean)
            self.register_buffer(f"{key}_std", std)

    # ---- normalization
    def set_stats(self, stats: dict) -> None:
        """stats = {"state": {"mean", "std"}, "actions": {"mean", "std"}} in robot units."""
        with torch.no_grad():
            for key, name in (("state", "state"), ("action", "actions")):
                for part in ("mean", "std"):
                    buf = getattr(self, f"{key}_{part}")
                    buf.copy_(torch.as_tensor(stats[name][part], dtype=buf.dtype))
            self.state_std.clamp_(min=1e-6)
            self.action_std.clamp_(min=1e-6)

    def stats(self) -> dict:
        return {"state": {"mean": self.state_mean.tolist(), "std": self.state_std.tolist()},
                "actions": {"mean": self.action_mean.tolist(), "std": self.action_std.tolist()}}

    def norm_state(self, s: torch.Tensor) -> torch.Tensor:
        return (s - self.state_mean) / self.state_std

    def norm_actions(self, a: torch.Tensor) -> torch.Tensor:
        return (a - self.action_mean) / self.action_std

    def denorm_actions(self, a: torch.Tensor) -> torch.Tensor:
        return a * self.action_std + self.action_mean

    # ---- condition
    def intent(self, vl: VLOutput) -> torch.Tensor:
        """g = AvgPool(C_text) (or the ablations: all VL tokens, or no intent)."""
        if self.cfg.routing_condition == "none":
            return vl.tokens.new_zeros(vl.tokens.shape[0], vl.tokens.shape[2])
        m = (vl.text if self.cfg.routing_condition == "text" else vl.valid).to(vl.tokens.dtype)
        return (vl.tokens * m[..., None]).sum(1) / m.sum(1, keepdim=True).clamp(min=1.0)

    def prepare(self, images: torch.Tensor, state: torch.Tensor, z_mod: torch.Tensor,
                depth: torch.Tensor | None = None, prompts: list[str] | None = None,
                ids: torch.Tensor | None = None, id_mask: torch.Tensor | None = None) -> dict:
        """Encode once per chunk: C(z_mod) = [Z_mod; Z_vl] or Z_vl per sample, g, K/V.

        images uint8 [B, n_cam, S, S, 3]; state normalized [B, state_dim]; z_mod [B] in {0,1};
        depth [B, n_cam, S, S] metres (needed when any z_mod = 1).
        """
        cond, valid, g, z_mod = self.condition(images, z_mod, depth, prompts, ids, id_mask)
        prep = self.dit.prepare(cond, valid, g, z_mod, state)
        prep["z_mod"] = z_mod
        return prep

    def condition(self, images: torch.Tensor, z_mod: torch.Tensor,
                  depth: torch.Tensor | None = None, prompts: list[str] | None = None,
                  ids: torch.Tensor | None = None, id_mask: torch.Tensor | None = None
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """The condition sequence C, its valid keys, the intent g, and z_mod as used (0 for
        a model without depth): what every DiT layer attends to and routes by."""
        vl = self.backbone(images, prompts, ids, id_mask)
        g = self.intent(vl)
        if self.depth is None:
            z_mod = torch.zeros_like(z_mod)
        cond, valid = vl.tokens, vl.valid
        if self.depth is not None and bool(z_mod.any()):
            if depth is None:
                raise ValueError("z_mod = 1 needs depth: pass depth, or z_mod = 0 without it")
            z_m = self.depth(depth)
            # Samples with z_mod = 0 mask their depth tokens out of attention: the same as
            # removing them from C, so a batch may mix both regimes.
            m_valid = z_mod.bool()[:, None].expand(z_m.shape[:2])
            cond = torch.cat([z_m, cond], dim=1)
            valid = torch.cat([m_valid, valid], dim=1)
        return cond, valid, g, z_mod

    def velocity(self, x: torch.Tensor, tau: torch.Tensor, prep: dict
                 ) -> tuple[torch.Tensor, list[Routing]]:
        return self.dit(x, tau, prep)

    # ---- training
    def loss(self, batch: dict, generator: torch.Generator | None = None,
             p_drop: float | None = None) -> tuple[torch.Tensor, dict]:
        """L = L_FM + lambda_sel L_sel + lambda_moe L_moe on a batch in robot units.

        batch: images {cam: uint8 [B,S,S,3]}, depth {cam: float [B,S,S]} (optional),
        depth_valid bool [B] (or z_mod), state [B, state_dim], actions [B, H+1, A],
        and prompt (list of str) or prompt_ids + prompt_mask. `p_drop`: the modality
        dropout rate (default: the config's; 0 measures the loss with depth wherever recorded).
        """
        cfg = self.cfg
        images = torch.stack([batch["images"][c] for c in cfg.cameras], dim=1)
        B = images.shape[0]
        dev = images.device
        avail = batch.get("depth_valid", batch.get("z_mod"))
        avail = (torch.ones(B, dtype=torch.bool, device=dev) if avail is None
                 else torch.as_tensor(avail, device=dev).bool())
        depth = None
        if self.depth is not None and batch.get("depth"):
            depth = torch.stack([batch["depth"][c] for c in cfg.cameras], dim=1)
        else:
            avail = torch.zeros_like(avail)
        rate = cfg.p_drop if p_drop is None else p_drop
        z_mod = modality_dropout(avail, rate, generator)
        prep = self.prepare(images, self.norm_state(batch["state"]), z_mod, depth,
                            prompts=batch.get("prompt"), ids=batch.get("prompt_ids"),
                            id_mask=batch.get("prompt_mask"))
        a = self.norm_actions(batch["actions"])
        eps = torch.randn(a.shape, generator=generator, device=dev)
        tau = torch.rand(B, generator=generator, device=dev)
        x = (1.0 - tau[:, None, None]) * eps + tau[:, None, None] * a
        v, routing = self.velocity(x, tau, prep)
        fm = ((v - (a - eps)) ** 2).mean()
        zero = fm.new_zeros(())
        sel = sum((selection_loss(r.p, cfg.capacity_ratio) for r in routing), zero)
        moe, util = zero, []
        for layer, r in zip(cfg.routed_layers, routing, strict=True):
            avail_e = self.dit.layers[layer].conditional.availability(prep["z_mod"])
            lb, frac = load_balance_loss(r.pi, r.experts, avail_e)
            moe = moe + lb
            util.append(frac.detach())
        total = fm + cfg.lambda_sel * sel + cfg.lambda_moe * moe
        info = {"fm": fm.detach(), "sel": sel.detach(), "moe": moe.detach(),
                "expert_util": torch.stack(util) if util else torch.zeros(0),
                "z_mod_rate": z_mod.float().mean()}
        return total, info

    # ---- inference
    @torch.no_grad()
    def sample(self, prep: dict, noise: torch.Tensor, guide: dict | None = None,
               trace: list | None = None) -> tuple[torch.Tensor, list[Routing]]:
        """Euler from x_0 = noise to x_1 (normalized); guide: normalized target + weights.

        A batch-1 `prep` serves a batch of N noises (N draws for one observation).
        Returns the final step's routing; `trace`, when given, gets each step's list."""
        n = noise.shape[0]
        if n > 1 and prep["prefix"].shape[0] == 1:
            prep = repeat_prep(prep, n)
        field = self.velocity_field(prep)
        if guide is None:
            return euler(field, noise, self.cfg.euler_steps, trace)
        return guided_euler(field, noise, self.cfg.euler_steps, guide["target"],
                            guide["weights"], guide["max_weight"], trace)

    def velocity_field(self, prep: dict):
        def field(x: torch.Tensor, tau: torch.Tensor):
            return self.velocity(x, tau, prep)

        return field
