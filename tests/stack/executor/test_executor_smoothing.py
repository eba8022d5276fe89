"""ruckig's step stopped at the joint ranges (community ruckig has no position limits)."""

from __future__ import annotations

import numpy as np

from stack.executor.config import ExecutorConfig
from stack.executor.smoothing import Smoother

GRIPPER = 6  # the left gripper's entry of the 14-vector


def test_a_gripper_opened_fast_stops_on_its_bound_instead_of_overshooting(desc):
    sm = Smoother(desc, ExecutorConfig().smoothing, 0.02)
    start = np.array(desc.home, float)
    start[GRIPPER] = desc.lo[GRIPPER]
    sm.reset(start)
    closing, out = start.copy(), np.zeros(14)
    closing[GRIPPER] = desc.hi[GRIPPER] + 0.05  # past the bound: ruckig alone passes it
    seen = []
    for _ in range(200):
        assert sm.step(closing, out)
        seen.append(out[GRIPPER])
    seen = np.array(seen)
    assert seen.max() <= desc.hi[GRIPPER] and seen[-1] == desc.hi[GRIPPER]
    assert sm.velocity[GRIPPER] == 0.0  # at rest on the bound, so the next target is smooth
    back = start.copy()
    for _ in range(200):
        assert sm.step(back, out)
    assert abs(out[GRIPPER] - desc.lo[GRIPPER]) < 1e-6
