"""The command guard: finite, in range, under the rate bounds, or hold."""

from __future__ import annotations

import numpy as np
import pytest

from safety.guard import CommandGuard

DT = 0.02
LO, HI = np.array([-1.0, 0.0]), np.array([1.0, 1.0])
VMAX, AMAX = np.array([2.0, 5.0]), np.array([10.0, 50.0])


@pytest.fixture
def guard():
    g = CommandGuard(LO, HI, VMAX, AMAX, DT, rate_tolerance=0.02, names=["waist", "gripper"])
    g.reset(np.array([0.0, 0.5]))
    return g


def test_a_smooth_command_passes(guard):
    for k in range(1, 20):
        q = np.array([0.5 * (1 - np.cos(0.05 * k)), 0.5])  # starts from rest
        assert guard.check(q).ok
        guard.accept(q)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_is_guard_nan(guard, bad):
    v = guard.check(np.array([bad, 0.5]))
    assert not v.ok and v.kind == "guard_nan" and "waist" in v.detail


def test_out_of_range_is_held(guard):
    guard.reset(np.array([0.0, 0.999]))
    v = guard.check(np.array([0.0, 1.01]))
    assert not v.ok and v.kind == "guard_clamp"
    assert "gripper" in v.detail and "outside" in v.detail
    assert guard.check(np.array([0.0, 1.0])).ok  # the bound itself is inside


def test_too_fast_is_held_and_the_tolerance_is_stated():
    guard = CommandGuard(LO, HI, VMAX, AMAX, DT, rate_tolerance=0.02, check_acceleration=False)
    guard.reset(np.array([0.0, 0.5]))
    step = VMAX[0] * DT
    assert guard.check(np.array([step * 1.01, 0.5])).kind == ""  # within 2 %: passes...
    v = guard.check(np.array([step * 1.05, 0.5]))
    assert not v.ok and v.kind == "guard_clamp" and "one step" in v.detail  # ...5 % does not


def test_too_sharp_an_acceleration_is_held(guard):
    guard.accept(np.array([0.0, 0.5]))  # at rest
    dv = AMAX[0] * DT * DT
    assert guard.check(np.array([dv, 0.5])).ok
    v = guard.check(np.array([3 * dv, 0.5]))  # within vmax, but from rest in one step
    assert not v.ok and "accelerates" in v.detail
    lax = CommandGuard(LO, HI, VMAX, AMAX, DT, check_acceleration=False)
    lax.reset(np.array([0.0, 0.5]))
    assert lax.check(np.array([3 * dv, 0.5])).ok


def test_a_wrong_shape_is_refused(guard):
    assert guard.check(np.zeros(3)).kind == "guard_nan"
