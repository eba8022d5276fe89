"""The episode's command audit and event log (stack/runtime/summary.py), on hand-made steps.

`limit_violations`, `non_finite_commands`, `max_speed_ratio` and `command_digest` in
summary.json come from `CommandAudit`: it must count what the robot really received,
independently of the guard that should have prevented it.
"""

from __future__ import annotations

import numpy as np
import pytest

from robots.aloha.interface import Observation
from safety.events import Event
from stack.runtime.step import StepRecord
from stack.runtime.summary import CommandAudit, EventLog

DT = 0.02
LO, HI = np.full(14, -1.0), np.full(14, 1.0)
VMAX = np.full(14, 2.0)  # rad/s: 0.04 rad per step at the limit


def _step(q, i: int = 0, z_mod: int = 1, events=()) -> StepRecord:
    q = np.asarray(q, dtype=np.float64)
    zero = np.zeros(14)
    return StepRecord(step=i, t=i * DT, obs=Observation(stamp=i * DT, qpos=zero, qvel=zero),
                      q_measured=zero, q_policy=q, q_limited=q, q_command=q, z_mod=z_mod,
                      events=list(events))


def _audit(commands) -> CommandAudit:
    audit = CommandAudit(LO, HI, VMAX, DT)
    for i, q in enumerate(commands):
        audit.on_step(_step(q, i))
    return audit


def _ramp(n: int, per_step: float) -> list[np.ndarray]:
    return [np.full(14, i * per_step) for i in range(n)]


def test_commands_in_range_and_in_speed_are_clean():
    audit = _audit(_ramp(10, 0.5 * VMAX[0] * DT))
    assert (audit.violations, audit.non_finite) == (0, 0)
    assert audit.max_speed_ratio == pytest.approx(0.5)


def test_a_command_out_of_range_is_one_violation():
    commands = [np.zeros(14) for _ in range(5)]
    commands[3][6] = HI[6] + 0.01
    audit = CommandAudit(LO, HI, np.full(14, 1e3), DT)  # speed is never the reason here
    for i, q in enumerate(commands):
        audit.on_step(_step(q, i))
    assert audit.violations == 1  # the out-of-range step; the next is back in range
    assert audit.non_finite == 0


def test_a_nan_command_is_counted_as_non_finite_and_a_violation():
    commands = [np.zeros(14) for _ in range(4)]
    commands[2][0] = np.nan
    audit = _audit(commands)
    assert audit.non_finite == 1
    assert audit.violations == 1
    assert np.isfinite(audit.max_speed_ratio)


def test_a_step_too_fast_is_measured_and_counted():
    commands = [np.zeros(14), np.zeros(14), np.full(14, 1.5 * VMAX[0] * DT), np.full(14, 0.06)]
    audit = _audit(commands)
    assert audit.max_speed_ratio == pytest.approx(1.5)
    assert audit.violations == 1  # the jump; the step after it stands still


def test_within_the_speed_tolerance_is_no_violation():
    audit = _audit(_ramp(5, 1.01 * VMAX[0] * DT))  # 1 % over, inside vel_tol = 2 %
    assert audit.violations == 0
    assert audit.max_speed_ratio == pytest.approx(1.01)


def test_the_digest_tells_command_streams_apart():
    base = _ramp(6, 0.01)
    nudged = [q.copy() for q in base]
    nudged[4][9] += 1e-9
    assert _audit(base).digest == _audit([q.copy() for q in base]).digest
    assert _audit(base).digest != _audit(nudged).digest
    assert _audit(base).digest != _audit(base[:-1]).digest


def test_event_log_counts_z_mod_switches_and_depth_share():
    log = EventLog()
    z = [1, 1, 0, 0, 0, 1, 1, 1]  # two switches, 5 of 8 steps with depth
    for i, zm in enumerate(z):
        events = [Event(t=i * DT, kind="z_mod_off", detail="depth lost")] if i == 2 else []
        log.on_step(_step(np.zeros(14), i, z_mod=zm, events=events))
    assert log.z_mod_switches == 2
    assert log.depth_available_fraction == pytest.approx(5 / 8)
    assert log.events == [{"t": round(2 * DT, 4), "kind": "z_mod_off", "detail": "depth lost"}]


def test_event_log_without_steps_reports_no_depth():
    assert EventLog().depth_available_fraction == 0.0


def test_event_log_records_holds_with_the_arms_speed_at_their_end():
    log = EventLog()
    q = np.zeros(14)
    for i in range(12):
        holding = 3 <= i < 9
        if i < 6:
            q = q + 0.01  # moving, also into the first held steps (decelerating)
        rec = _step(q.copy(), i)
        rec.holding = holding
        log.on_step(rec)
    assert log.holds == [{"start": round(3 * DT, 4), "end": round(9 * DT, 4), "end_speed": 0.0}]


def test_event_log_counts_depth_sent_and_depth_experts_used_while_z_mod_is_0():
    from stack.runtime.step import ChunkEvent

    log = EventLog()
    sent = _step(np.zeros(14), 0, z_mod=0)
    sent.request_z_mod, sent.policy_input = 0, {"depth": {"cam_high": np.zeros((4, 4))}}
    log.on_step(sent)  # depth in a request while z_mod = 0
    routed = _step(np.zeros(14), 5, z_mod=0)
    routed.chunk = ChunkEvent(np.zeros((17, 14), np.float32), 0, 5, 0.1, routing=[
        {"layer": 1, "experts": np.array([0, 4, 5, 1]), "n_general": 4, "n_modality": 2}])
    log.on_step(routed)  # two tokens of the z_mod = 0 request went to depth experts
    assert (log.depth_requests_while_off, log.modality_routing_without_depth) == (1, 2)


def test_frame_age_is_that_of_the_oldest_frame_each_request_sent():
    from robots.aloha.interface import CameraFrame

    log = EventLog()
    img = np.zeros((4, 4, 3), np.uint8)
    for i, (stamps, sent) in enumerate([((0.00, 0.00), True), ((0.00, 0.04), False),
                                        ((0.04, 0.00), True), ((0.08, 0.10), True)]):
        rec = _step(np.zeros(14), i)
        rec.t = 0.04 * i
        rec.obs.cams = {c: CameraFrame(img, s) for c, s in zip(("a", "b"), stamps, strict=True)}
        if sent:
            rec.policy_input, rec.request_z_mod = {"images": {"a": img, "b": img}}, 1
        log.on_step(rec)
    age = log.frame_age()
    assert age["requests"] == 3 and age["ms_max"] == pytest.approx(80.0)  # step 2: 0.08 - 0
    assert age["ms_p50"] == pytest.approx(40.0)  # step 3: 0.12 - 0.08


def test_frame_age_on_a_robot_clock_that_does_not_start_at_zero():
    # a robot's stamps are on its monotonic clock (thousands of seconds), the record's t on
    # the episode's: the age is taken on the robot's clock, not between the two
    from robots.aloha.interface import CameraFrame

    log = EventLog()
    img = np.zeros((4, 4, 3), np.uint8)
    rec = _step(np.zeros(14), 3)
    rec.t, rec.clock_origin = 0.06, 1530.0
    rec.obs.cams = {"a": CameraFrame(img, 1530.03)}
    rec.policy_input, rec.request_z_mod = {"images": {"a": img}}, 1
    log.on_step(rec)
    assert log.frame_age()["ms_max"] == pytest.approx(30.0)
