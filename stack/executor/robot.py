"""What the executor needs to know about the robot, and the joint-vector layout.

The robot description (robots/aloha/description.py) provides these arrays; the
executor only relies on this small protocol so that any arm with the same
14-vector convention (DESIGN.md section 4) fits.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from robots.aloha.description import ARM_INDEX, ARM_JOINTS, GRIPPER_INDEX, SIDES
from stack.errors import UserError

__all__ = ["ARM", "ARM_JOINTS", "GRIPPERS", "SIDES", "JointLimits", "check_limits"]

ARM = np.array(ARM_INDEX)  # arm entries of the 14-vector (radians)
GRIPPERS = np.array(GRIPPER_INDEX)  # gripper entries (normalized, 0 closed, 1 open)


class JointLimits(Protocol):
    """Per-entry limits of the 14-vector: ranges, and velocity/acceleration/jerk bounds."""

    lo: np.ndarray
    hi: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    jmax: np.ndarray
    home: np.ndarray


def check_limits(desc: JointLimits) -> None:
    """A description the executor can trust, or a ValueError naming the bad field."""
    for name in ("lo", "hi", "vmax", "amax", "jmax", "home"):
        a = np.asarray(getattr(desc, name, None), dtype=float)
        if a.shape != (14,) or not np.all(np.isfinite(a)):
            raise UserError(f"robot description field {name} must be 14 finite numbers")
    if np.any(np.asarray(desc.lo) >= np.asarray(desc.hi)):
        raise UserError("robot description has a joint with lo >= hi")
    for name in ("vmax", "amax", "jmax"):
        if np.any(np.asarray(getattr(desc, name)) <= 0):
            raise UserError(f"robot description field {name} must be positive")
