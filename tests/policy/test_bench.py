"""`stack bench policy`'s FLOP accounting on a small config (the timings live in the bench)."""

from __future__ import annotations

from stack.bench.policy import dit_ratios
from tests.policy.conftest import small_config


def test_counted_flops_follow_the_paper_bound():
    # F_CoRE / F_dense = 1 - (1 - rho) eta, up to routing overhead
    for rho in (0.5, 0.3):
        r = dit_ratios(small_config(capacity_ratio=rho), batch=2, cond_len=40, rounds=1)
        assert 0.1 < r["eta"] < 1.0
        assert abs(r["flops"] - r["bound"]) < 0.02, r
        assert r["flops"] < 1.0 - 0.5 * (1.0 - rho) * r["eta"]  # the compute really shrinks
