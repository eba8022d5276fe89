"""Each blending strategy on hand-made chunks."""

from __future__ import annotations

import numpy as np
import pytest

from stack.executor.blending import Chunk, OpenLoop, RealTimeChunking, TemporalEnsemble
from stack.executor.blending.rtc import prefix_weights
from stack.executor.blending.temporal_ensemble import ensemble_weights


def ramp(start: float, n: int = 10, slope: float = 1.0) -> np.ndarray:
    """A chunk whose entry k is start + slope * k on every joint (easy to read back)."""
    return (start + slope * np.arange(n, dtype=np.float32))[:, None].repeat(14, 1)


def targets(blender, steps) -> list[float | None]:
    out = np.zeros(14)
    return [float(out[0]) if blender.target(s, out) else None for s in steps]


def test_open_loop_runs_a_chunk_then_switches_when_the_next_is_usable():
    b = OpenLoop()
    b.add(Chunk(ramp(0.0), obs_step=0, active_step=0))
    assert targets(b, range(3)) == [0.0, 1.0, 2.0]
    b.add(Chunk(ramp(100.0), obs_step=4, active_step=6))  # computed at 4, usable at 6
    assert targets(b, range(3, 9)) == [3.0, 4.0, 5.0, 102.0, 103.0, 104.0]


def test_open_loop_holds_the_last_action_past_the_end_and_nothing_before_the_first():
    b = OpenLoop()
    assert targets(b, [0]) == [None]  # cold start: the executor holds the measured pose
    b.add(Chunk(ramp(0.0, n=4), obs_step=0, active_step=2))
    assert targets(b, [0, 1, 2, 3, 7, 50]) == [None, None, 2.0, 3.0, 3.0, 3.0]


def test_temporal_ensemble_weights_follow_act():
    w = ensemble_weights(3, 0.5)
    assert w == pytest.approx(np.exp(-0.5 * np.arange(3)) / np.exp(-0.5 * np.arange(3)).sum())
    assert w[0] > w[1] > w[2]  # m > 0: the oldest prediction weighs most
    assert ensemble_weights(4, 0.0) == pytest.approx([0.25] * 4)


def test_temporal_ensemble_averages_every_covering_chunk():
    m = 0.3
    b = TemporalEnsemble(m)
    b.add(Chunk(ramp(0.0), obs_step=0, active_step=0))  # step s -> s
    b.add(Chunk(ramp(50.0), obs_step=2, active_step=3))  # step s -> 48 + s
    b.add(Chunk(ramp(200.0), obs_step=4, active_step=4))  # step s -> 196 + s
    w2 = ensemble_weights(2, m)
    w3 = ensemble_weights(3, m)
    got = targets(b, [1, 3, 5, 9, 10])
    assert got[0] == pytest.approx(1.0)  # only the first chunk
    assert got[1] == pytest.approx(w2 @ [3.0, 51.0])  # second usable from 3
    assert got[2] == pytest.approx(w3 @ [5.0, 53.0, 201.0])
    assert got[3] == pytest.approx(w3 @ [9.0, 57.0, 205.0])
    assert got[4] == pytest.approx(w2 @ [58.0, 206.0])  # the first ended at step 9


def test_rtc_prefix_weights_are_frozen_then_soft_then_zero():
    w = prefix_weights(length=12, delay=3, overlap=8, schedule="exp")
    assert np.all(w[:3] == 1.0)
    assert np.all(np.diff(w[3:8]) < 0) and 0 < w[7] < w[3] < 1
    assert np.all(w[8:] == 0.0)
    c = (8 - 5) / (8 - 3 + 1)
    assert w[5] == pytest.approx(c * np.expm1(c) / np.expm1(1.0))
    assert np.all(prefix_weights(12, 3, 8, "hard")[3:] == 0.0)
    assert prefix_weights(12, 3, 8, "linear")[5] == pytest.approx(c)
    # a delay longer than the overlap freezes the whole delay
    assert np.all(prefix_weights(12, 10, 8)[:10] == 1.0)


def test_rtc_guide_is_what_will_run_reindexed_and_never_zero_padded():
    b = RealTimeChunking()
    assert b.guide(0, 3, 5.0) is None  # cold start
    old = ramp(1.0, n=10)  # steps 0..9 -> 1..10
    b.add(Chunk(old, obs_step=0, active_step=0))
    g = b.guide(6, 2, 5.0)
    assert g["actions"].shape == (10, 14) and g["actions"].dtype == np.float32
    np.testing.assert_array_equal(g["actions"][:4, 0], [7.0, 8.0, 9.0, 10.0])  # steps 6..9
    np.testing.assert_array_equal(g["actions"][4:, 0], 10.0)  # past its end: held, not 0
    assert np.all(g["weights"][:2] == 1.0) and np.all(g["weights"][4:] == 0.0)
    assert 0 < g["weights"][2] < 1 and g["max_weight"] == 5.0


def test_rtc_runs_the_frozen_prefix_exactly_whatever_the_sampler_returned():
    b = RealTimeChunking()
    old = ramp(1.0, n=10)
    b.add(Chunk(old, obs_step=0, active_step=0))
    g = b.guide(5, 3, 5.0)
    new = ramp(-40.0, n=10)  # a sampler that ignored the guide entirely
    b.add_guided(Chunk(new.astype(np.float64), obs_step=5, active_step=6), g)  # early answer
    got = targets(b, range(4, 11))
    assert got[:4] == [5.0, 6.0, 7.0, 8.0]  # steps 4..7: the old chunk's actions, exactly
    assert got[4:] == [-37.0, -36.0, -35.0]  # from step 8 (5 + 3) the new chunk's own


def test_rtc_delay_longer_than_planned_keeps_the_old_chunk_until_the_new_arrives():
    b = RealTimeChunking()
    b.add(Chunk(ramp(1.0, n=10), obs_step=0, active_step=0))
    g = b.guide(4, 2, 5.0)  # planned: usable at 6
    b.add_guided(Chunk(ramp(-40.0, n=10).astype(np.float64), obs_step=4, active_step=9), g)
    assert targets(b, range(5, 11)) == [6.0, 7.0, 8.0, 9.0, -35.0, -34.0]
