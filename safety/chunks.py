"""What a chunk the robot may run is: the one definition, for the supervisor (which holds
on a bad one) and the executor (which refuses one that reached it anyway)."""

from __future__ import annotations

import numpy as np

JOINTS = 14  # the joint vector of DESIGN.md section 4


def chunk_problem(actions: np.ndarray) -> str:
    """"" for a float [H+1, 14] chunk (H + 1 >= 1) of finite targets, else what is wrong."""
    a = np.asarray(actions)
    if a.dtype.kind != "f" or a.ndim != 2 or a.shape[1] != JOINTS or len(a) < 1:
        return f"chunk of shape {a.shape} and dtype {a.dtype}, not float [H+1, {JOINTS}]"
    bad = int(np.count_nonzero(~np.isfinite(a)))
    return f"chunk of shape {a.shape} holds {bad} NaN/Inf values" if bad else ""
