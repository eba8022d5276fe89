"""What the executor promises, whatever the policy sends.

Adversarial chunk sources (random jumps, far out of range, reversed, NaN) through all
three strategies: the command stays inside the ranges, under the velocity,
acceleration and jerk bounds, and has no jump at a seam. Tolerances: velocity and
acceleration by finite differences within 1e-6 relative of ruckig's bounds (they are
averages of the continuous profile, which ruckig keeps exactly); jerk within 1e-6 too.
"""

from __future__ import annotations

import numpy as np
import pytest

from stack.errors import UserError
from stack.executor import Executor, ExecutorConfig
from stack.executor.robot import ARM
from tests.stack.executor.drive import Distances, run

DT = 0.02
H1 = 17  # chunk length


def jumps(seed):
    rng = np.random.default_rng(seed)

    def source(step, q):
        return (q + rng.normal(0, 1.0, 14) + rng.normal(0, 0.3, (H1, 14))).astype(np.float32)

    return source


def out_of_range(seed):
    rng = np.random.default_rng(seed)

    def source(step, q):
        return rng.choice([-10.0, 10.0], size=(H1, 14)).astype(np.float32)

    return source


def reversed_chunks(seed):
    rng = np.random.default_rng(seed)
    sweep = np.linspace(-1.0, 1.0, H1)[:, None] * rng.uniform(0.5, 1.0, 14)
    home = np.array([0.0, -0.5, 0.8, 0.0, 0.0, 0.0, 0.5] * 2)

    def source(step, q):
        sign = 1.0 if (step // 5) % 2 == 0 else -1.0  # each chunk runs back the last one
        return (home + sign * sweep).astype(np.float32)

    return source


def sometimes_nan(seed):
    rng = np.random.default_rng(seed)
    inner = jumps(seed)

    def source(step, q):
        a = inner(step, q)
        if rng.random() < 0.4:
            a[rng.integers(H1), rng.integers(14)] = np.nan
        return a

    return source


SOURCES = {"jumps": jumps, "out_of_range": out_of_range, "reversed": reversed_chunks}


def check_bounds(trace, desc, cfg):
    lo, hi = np.asarray(desc.lo), np.asarray(desc.hi)
    q = trace.commands
    assert np.all(np.isfinite(q))
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    v, a, j = trace.rates(DT)
    tol = 1 + 1e-6
    assert np.all(np.abs(v) <= np.asarray(desc.vmax) * cfg.smoothing.velocity_scale * tol)
    assert np.all(np.abs(a) <= np.asarray(desc.amax) * cfg.smoothing.acceleration_scale * tol)
    assert np.all(np.abs(j) <= np.asarray(desc.jmax) * cfg.smoothing.jerk_scale * tol)
    assert np.all(np.abs(v[:, ARM]) < np.pi)  # the bound: under pi rad/s, every step


@pytest.mark.parametrize("strategy", ["open_loop", "temporal_ensemble", "rtc"])
@pytest.mark.parametrize("name", list(SOURCES))
def test_commands_stay_inside_ranges_and_rate_bounds(desc, arms_model, strategy, name):
    cfg = ExecutorConfig(strategy=strategy, replan=5)
    trace = run(cfg, desc, arms_model, SOURCES[name](1), steps=150, delay=3)
    check_bounds(trace, desc, cfg)
    assert not [e for e in trace.events if e.kind.startswith("guard")]  # the guard had no work
    # (check_bounds holds every step, so the step into each new chunk too: no seam jump)
    assert len(trace.seams) >= 20  # the sources' chunks did arrive and take over
    # and the chunks did drive it: it moved a lot
    assert np.ptp(trace.commands[:, ARM], axis=0).max() > 0.5


@pytest.mark.parametrize("strategy", ["open_loop", "rtc"])
def test_nan_chunks_are_refused_and_never_reach_the_robot(desc, arms_model, strategy):
    cfg = ExecutorConfig(strategy=strategy, replan=5)
    trace = run(cfg, desc, arms_model, sometimes_nan(2), steps=120, delay=2)
    check_bounds(trace, desc, cfg)
    refused = [e for e in trace.events if e.kind == "guard_nan"]
    assert refused and all("NaN" in e.detail for e in refused)


def test_delays_longer_than_planned_do_not_jump(desc, arms_model):
    cfg = ExecutorConfig(strategy="rtc", replan=4)
    late = run(
        cfg, desc, arms_model, jumps(3), steps=120, delay=2, usable_delay=lambda k: 2 + k % 7
    )
    check_bounds(late, desc, cfg)


def test_cold_start_holds_the_measured_pose_until_the_first_chunk(desc, arms_model, cfg):
    ex = Executor(cfg, desc, arms_model, chunk_rows=17)
    q0 = np.asarray(desc.home) + 0.1  # not the home pose, not zeros
    q0[[6, 13]] = 0.7
    ex.reset(q0)
    for step in range(5):
        r = ex.step(step, q0)
        np.testing.assert_allclose(r.q_command, q0, atol=1e-12)
        np.testing.assert_allclose(r.q_policy, q0, atol=1e-12)
    ex.add_chunk(np.tile(q0 + 0.5, (H1, 1)).astype(np.float32), obs_step=5, usable_step=5)
    moved = ex.step(5, q0).q_command - q0
    assert 0 < np.abs(moved).max() <= np.pi * DT


def test_two_arms_driven_at_each_other_stop_at_the_margin(desc, arms_model):
    cfg = ExecutorConfig(strategy="open_loop", replan=10)
    dist = Distances(arms_model)
    target = np.asarray(desc.home, float).copy()
    target[[0, 7]] = [-0.3, 0.3]  # both waists swing inward
    target[[1, 8, 2, 9]] = 0.0  # arms stretched out: they cross in the middle
    assert dist.arms(target) < 0  # the target itself is a collision

    def source(step, q):
        return np.tile(target, (H1, 1)).astype(np.float32)

    trace = run(cfg, desc, arms_model, source, steps=200, delay=0)
    check_bounds(trace, desc, cfg)
    m = cfg.limits.collision.min_distance
    d_path = np.array([dist.arms(q) for q in trace.limited[::2]])
    d = np.array([dist.arms(q) for q in trace.commands[::2]])
    assert d_path.min() >= m - 0.0015  # the limited path: within the linearization's error
    assert d.min() >= m - 0.006  # the command: ruckig's chord may cut the path's corner
    assert d[-1] < m + 0.02  # they did close in up to the margin
    assert any(e.kind == "collision_margin" for e in trace.events)


def test_an_arm_pushed_into_the_table_stops_above_it(desc, arms_model):
    cfg = ExecutorConfig(strategy="open_loop", replan=10)
    dist = Distances(arms_model)
    target = np.asarray(desc.home, float).copy()
    target[[1, 8]] = 1.0  # shoulders far forward: the forearms would dive into the table
    assert dist.table_min(target) < 0

    def source(step, q):
        return np.tile(target, (H1, 1)).astype(np.float32)

    trace = run(cfg, desc, arms_model, source, steps=150, delay=0)
    m = cfg.limits.collision.table_min_distance
    assert min(dist.table_min(q) for q in trace.limited[::2]) >= m - 0.0015
    # a full-speed dive: ruckig's chord from the lagging command cuts the path's corner
    assert min(dist.table_min(q) for q in trace.commands[::2]) >= m - 0.006


def test_safe_hold_brakes_to_rest_within_the_bounds_and_resume_follows_again(desc, arms_model):
    cfg = ExecutorConfig(strategy="open_loop", replan=100)
    ex = Executor(cfg, desc, arms_model, chunk_rows=17)
    ex.reset(desc.home)
    far = np.asarray(desc.home).copy()
    far[[0, 7]] = [2.5, -2.5]
    ex.add_chunk(np.tile(far, (60, 1)).astype(np.float32), 0, 0)
    qs = [ex.step(k, desc.home).q_command for k in range(15)]
    speed_at_hold = np.abs(qs[-1] - qs[-2]).max() / DT
    assert speed_at_hold > 1.0  # moving fast
    ev = ex.safe_hold("rgb lost", t=0.3)
    assert ev.kind == "safe_hold"
    held = [ex.step(k, desc.home) for k in range(15, 80)]
    assert all(r.holding for r in held)
    qs += [r.q_command for r in held]
    q = np.array(qs)
    v = np.diff(q, axis=0) / DT
    a = np.diff(q, 2, axis=0) / DT**2
    assert np.all(np.abs(a) <= np.asarray(desc.amax) * (1 + 1e-6))
    # braking: at most the speed gained while the acceleration ramps down (a² / 2j = 0.4)
    assert np.abs(v[14:]).max() <= speed_at_hold + 0.45
    assert np.abs(v[-10:]).max() < 1e-9  # at rest, and staying
    assert np.abs(q[-1, [0, 7]] - far[[0, 7]]).min() > 0.3  # stopped well short of the target
    np.testing.assert_allclose(q[-1, [6, 13]], q[14, [6, 13]], atol=1e-9)  # grippers kept
    ex.resume(t=1.6)
    ex.add_chunk(np.tile(far, (60, 1)).astype(np.float32), 80, 80)
    for k in range(80, 250):
        last = ex.step(k, desc.home).q_command
    np.testing.assert_allclose(last[[0, 7]], far[[0, 7]], atol=1e-3)


def test_the_guard_holds_when_a_stage_misbehaves(desc, arms_model, cfg, monkeypatch):
    ex = Executor(cfg, desc, arms_model, chunk_rows=17)
    ex.reset(desc.home)
    ex.step(0, desc.home)

    def broken(target, out):
        out[:] = np.nan
        return True

    monkeypatch.setattr(ex.smoother, "step", broken)
    r = ex.step(1, desc.home)
    assert [e.kind for e in r.events] == ["guard_nan"]
    np.testing.assert_array_equal(r.q_command, desc.home)  # the last good command


def test_same_seed_same_commands(desc, arms_model):
    cfg = ExecutorConfig(strategy="temporal_ensemble", replan=3)
    a = run(cfg, desc, arms_model, jumps(5), steps=60).commands
    b = run(cfg, desc, arms_model, jumps(5), steps=60).commands
    np.testing.assert_array_equal(a, b)


def test_a_start_outside_the_ranges_is_refused_with_a_clear_message(desc, arms_model, cfg):
    ex = Executor(cfg, desc, arms_model, chunk_rows=17)
    q = np.asarray(desc.home, float).copy()
    q[1] = desc.hi[1] + 0.3
    with pytest.raises(UserError, match="left shoulder .* outside its range"):
        ex.reset(q)
    q[1] = desc.hi[1] + 0.01  # a reading just past the bound: starts at the bound...
    ex.reset(q)
    steps = [ex.step(k, q).q_command[1] for k in range(30)]
    assert desc.hi[1] - 1e-3 <= steps[0] <= desc.hi[1]
    # ...and eases back inside the range margin, without a jump
    assert np.all(np.diff(steps) <= 0) and steps[-1] < desc.hi[1] - 0.01
