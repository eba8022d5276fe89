"""Routing regularizers (paper, Appendix "Routing Regularization")."""

from __future__ import annotations

import torch


def selection_loss(p: torch.Tensor, rho: float) -> torch.Tensor:
    """One layer's L_sel = ((1/L_a) sum_i p_i - rho)^2, averaged over the batch. p [B, L_a]."""
    return ((p.mean(dim=1) - rho) ** 2).mean()


def _balance(pi: torch.Tensor, e: torch.Tensor, avail: torch.Tensor) -> torch.Tensor:
    """|E_avail| sum_{e in E_avail} P_e F_e over one group's selected tokens (pi [N, E])."""
    P = pi.mean(dim=0)
    F = torch.zeros_like(P).index_add_(0, e, torch.ones_like(e, dtype=P.dtype)) / e.numel()
    return avail.sum() * (P * F * avail).sum()


def load_balance_loss(pi: torch.Tensor, experts: torch.Tensor, avail: torch.Tensor
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """One layer's L_moe over the selected tokens of a batch, and the assignment fractions.

    pi [B, k, E], experts [B, k], avail [B, E] (M_e(z_mod) per sample). The available set
    depends on z_mod, so samples are grouped by it; each group's loss is weighted by its
    share of the selected tokens (a batch of one regime is exactly the paper's formula).
    """
    B, k, E = pi.shape
    total = pi.new_zeros(())
    for row in torch.unique(avail, dim=0):
        members = (avail == row).all(dim=1)
        n = int(members.sum())
        total = total + (n / B) * _balance(pi[members].reshape(-1, E),
                                           experts[members].reshape(-1), row)
    counts = torch.zeros(E, dtype=pi.dtype, device=pi.device)
    counts.index_add_(0, experts.reshape(-1), torch.ones(B * k, dtype=pi.dtype, device=pi.device))
    return total, counts / (B * k)
