"""FLOP counting for the Action DiT with torch's FlopCounterMode.

torch's counter has no formula for `_grouped_mm` (the expert dispatch) nor for CPU flash
attention, so they are registered here. In grouped_mm each row of the token matrix meets
exactly one expert's weights: 2 * tokens * in * out, as a dense matmul over those tokens.
"""

from __future__ import annotations

import torch
from torch.utils.flop_counter import FlopCounterMode, register_flop_formula

_registered = False


def _grouped_mm_flops(a_shape, b_shape, *args, **kwargs) -> int:
    if len(a_shape) == 2 and len(b_shape) == 3:  # [tokens, K] x [E, K, N] with offsets
        return 2 * a_shape[0] * a_shape[1] * b_shape[2]
    raise NotImplementedError(f"grouped_mm flops for {a_shape} x {b_shape}")


def _sdpa_cpu_flops(q_shape, k_shape, v_shape, *args, **kwargs) -> int:
    # [B, heads, Lq, dh] x [B, heads, Lk, dh]: scores Q K^T and the weighted sum A V
    b, h, lq, dh = q_shape
    return 4 * b * h * lq * k_shape[2] * dh


def ensure_formulas() -> None:
    """Add formulas the installed torch lacks (CPU flash attention, grouped_mm)."""
    global _registered
    if _registered:
        return
    from torch.utils.flop_counter import flop_registry

    for op, fn in ((torch.ops.aten._grouped_mm, _grouped_mm_flops),
                   (torch.ops.aten._scaled_dot_product_flash_attention_for_cpu, _sdpa_cpu_flops)):
        if op.default not in flop_registry and op not in flop_registry:
            register_flop_formula(op)(fn)
    _registered = True


def count_flops(fn, *args, **kwargs) -> tuple[int, dict[str, int]]:
    """Total FLOPs of fn(*args) and FLOPs per module (FlopCounterMode's module names)."""
    ensure_formulas()
    with FlopCounterMode(display=False) as counter:
        fn(*args, **kwargs)
    per_module = {name: sum(v.values()) for name, v in counter.get_flop_counts().items()}
    return counter.get_total_flops(), per_module
