"""The policy face (DESIGN.md section 8): what the stack calls, whoever computes the chunk.

`policy.Policy` (a CoRE-VLA or dense model on this machine) has it, and so do the twin's
scripted expert (robots/aloha/twin_backend.py), a policy served over zenoh
(stack/transport/client.py) and the fault wrapper (stack/faults/wrappers.py). A
capability is an attribute of the face, never a guess: a policy that takes no guidance
says `supports_guidance = False`, one that is not a CoRE-VLA says `num_action_tokens =
None`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol


class PolicyFace(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def horizon(self) -> int:
        """Rows of a chunk, H + 1 (targets for steps t ... t + H)."""

    @property
    def action_dim(self) -> int: ...

    @property
    def state_dim(self) -> int: ...

    @property
    def cameras(self) -> Sequence[str]:
        """The cameras it reads; a request without one of them is not sent."""

    @property
    def image_size(self) -> int | None:
        """Frames are letterboxed to this square; None: it takes any size."""

    @property
    def uses_depth(self) -> bool:
        """It reads depth when z_mod = 1, so the stack monitors depth for it."""

    @property
    def supports_guidance(self) -> bool:
        """It takes real-time-chunking guidance (`guide`) while it denoises."""

    @property
    def num_action_tokens(self) -> int | None:
        """L_a, for the routing view; None for a policy without CoRE layers."""

    @property
    def capacity_ratio(self) -> float | None:
        """rho, the share of action tokens each CoRE layer selects; None without CoRE layers."""

    def infer(self, obs: dict[str, Any], z_mod: int = 1, seed: int = 0,
              guide: dict[str, Any] | None = None) -> dict[str, Any]:
        """{"actions": float32[horizon, 14], "routing": [...], ...} for the observation dict
        of DESIGN.md section 4; a fixed seed gives the same chunk for the same input."""
        ...
