"""The limits filter's own pieces, checked against mink and plain geometry."""

from __future__ import annotations

import mink
import numpy as np

from stack.executor.config import LimitsConfig
from stack.executor.limits import LimitsFilter


def test_the_table_cull_gives_exactly_minks_rows(desc, arms_model):
    f = LimitsFilter(arms_model, desc, LimitsConfig(), 0.02)
    table = f.collisions[-1][0]
    assert table._usable and len(table.geom_id_pairs) == 18
    plain = mink.CollisionAvoidanceLimit.__new__(mink.CollisionAvoidanceLimit)
    plain.__dict__.update(table.__dict__)
    plain.broadphase = False  # every pair through the narrow phase
    rng = np.random.default_rng(0)
    live = 0
    for _ in range(100):
        f.reset(np.clip(desc.home + rng.normal(0, 0.6, 14), desc.lo, desc.hi))
        f.configuration.update(f.q)
        a = table.compute_qp_inequalities(f.configuration, 0.02)
        b = plain.compute_qp_inequalities(f.configuration, 0.02)
        np.testing.assert_array_equal(a.h, b.h)
        np.testing.assert_array_equal(a.G, b.G)
        live += int(np.isfinite(a.h).sum())
    assert live > 50  # the configurations did bring links near the table


def test_range_and_velocity_bounds_hold_for_a_far_target(desc, arms_model):
    cfg = LimitsConfig()
    f = LimitsFilter(arms_model, desc, cfg, 0.02)
    f.reset(desc.home)
    target = np.where(np.arange(14) % 2 == 0, 50.0, -50.0)
    out, prev = np.zeros(14), np.asarray(desc.home, float).copy()
    for _ in range(400):
        f.step(target, out)
        step = np.abs(out - prev)
        assert np.all(step <= np.asarray(desc.vmax) * cfg.velocity_scale * 0.02 + 1e-12)
        prev = out.copy()
    arm = np.r_[0:6, 7:13]
    lo, hi = np.asarray(desc.lo), np.asarray(desc.hi)
    assert np.all(out[arm] >= lo[arm] + cfg.range_margin - 1e-9)
    assert np.all(out[arm] <= hi[arm] - cfg.range_margin + 1e-9)
    assert np.all((out[[6, 13]] == 0.0) | (out[[6, 13]] == 1.0))  # grippers: clamped
