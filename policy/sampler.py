"""Integrating the velocity field: plain Euler, and Euler with real-time-chunking guidance.

Guidance follows Black, Galliker & Levine (2025), "Real-Time Execution of Action
Chunking Flow Policies": at each step the denoised estimate A1 = x + (1 - tau) v is
pulled toward the previous chunk on a weighted prefix by a vector-Jacobian product,

    v' = v + min(beta, (1 - tau) / (tau r^2)) * [(Y - A1) * W]^T dA1/dx,
    r^2 = (1 - tau)^2 / (tau^2 + (1 - tau)^2),

and beta (max_weight) clips the guidance weight (it is unbounded as tau -> 0).
"""

from __future__ import annotations

from collections.abc import Callable

import torch

Field = Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, list]]


def _tau(x: torch.Tensor, k: int, steps: int) -> torch.Tensor:
    return torch.full((x.shape[0],), k / steps, dtype=x.dtype, device=x.device)


def euler(field: Field, x: torch.Tensor, steps: int, trace: list | None = None
          ) -> tuple[torch.Tensor, list]:
    """x_{k+1} = x_k + (1/K) f(x_k, tau_k), tau_k = k/K, from noise x_0 to x_1.

    Returns the final step's routing; `trace` (a list), when given, gets every step's."""
    routing: list = []
    for k in range(steps):
        v, routing = field(x, _tau(x, k, steps))
        if trace is not None:
            trace.append(routing)
        x = x + v / steps
    return x, routing


def guidance_weight(tau: float, max_weight: float) -> float:
    if tau <= 0.0:
        return max_weight
    r2 = (1.0 - tau) ** 2 / (tau**2 + (1.0 - tau) ** 2)
    return min(max_weight, (1.0 - tau) / (tau * r2))


def guided_euler(field: Field, x: torch.Tensor, steps: int, target: torch.Tensor,
                 weights: torch.Tensor, max_weight: float, trace: list | None = None
                 ) -> tuple[torch.Tensor, list]:
    """Euler with prefix guidance toward `target` [B, H+1, A], weights [B, H+1] in [0, 1];
    `trace` as for `euler`."""
    routing: list = []
    w = weights[..., None]
    for k in range(steps):
        tau = k / steps
        with torch.enable_grad():
            xg = x.detach().requires_grad_(True)
            v, routing = field(xg, _tau(x, k, steps))
            if trace is not None:
                trace.append(routing)
            a1 = xg + (1.0 - tau) * v
            (vjp,) = torch.autograd.grad(a1, xg, (target - a1.detach()) * w)
        x = x + (v.detach() + guidance_weight(tau, max_weight) * vjp) / steps
    # The frozen prefix (weight 1) is what the robot executes while this chunk is being
    # computed: it is taken exactly from the previous chunk, so the seam cannot jump.
    frozen = weights >= 1.0
    x = torch.where(frozen[..., None], target, x)
    return x.detach(), routing
