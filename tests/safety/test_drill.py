"""Judging a drill from an episode summary: reactions within their bounds, nothing else."""

from safety.drill import Drill, Reaction, judge

CLEAN = {"end_reason": "time limit", "limit_violations": 0, "non_finite_commands": 0,
         "max_speed_ratio": 0.8}


def summary(events, **kw):
    return {**CLEAN, "safety_events": [{"t": t, "kind": k, "detail": d} for t, k, d in events],
            **kw}


DEPTH = Drill("depth_lost_one", ("depth:cam_high:drop@2.0",), 2.0,
              expect=(Reaction("z_mod_off", 0.1),), forbid=("safe_hold",))
RGB = Drill("rgb_frozen", ("rgb:cam_high:freeze@2.0",), 2.0,
            expect=(Reaction("rgb_frozen", 0.5), Reaction("safe_hold", 0.02, after="rgb_frozen")))


def test_a_drill_within_its_bounds_passes_with_the_times_measured():
    r = judge(DEPTH, summary([(1.0, "z_mod_on", ""), (2.08, "depth_invalid", "cam_high/depth"),
                              (2.08, "z_mod_off", "cam_high/depth: stale")]))
    assert r.passed and r.failures == []
    assert r.measured["z_mod_off_ms"] == 80.0
    assert "z_mod_off within 100 ms" in r.expected and "no safe_hold" in r.expected


def test_late_missing_or_forbidden_reactions_fail_with_reasons():
    late = judge(DEPTH, summary([(2.2, "z_mod_off", "")]))
    assert not late.passed and "bound 100 ms" in late.failures[0]
    missing = judge(DEPTH, summary([(1.5, "z_mod_off", "")]))  # before the fault: not it
    assert not missing.passed and "no z_mod_off" in missing.failures[0]
    held = judge(DEPTH, summary([(2.05, "z_mod_off", ""), (2.05, "safe_hold", "")]))
    assert not held.passed and "safe_hold" in held.failures[0]


def test_reaction_timed_from_another_event():
    ok = judge(RGB, summary([(2.4, "rgb_frozen", ""), (2.4, "safe_hold", "")]))
    assert ok.passed and ok.measured["safe_hold_ms_after_rgb_frozen"] == 0.0
    slow = judge(RGB, summary([(2.4, "rgb_frozen", ""), (2.46, "safe_hold", "")]))
    assert not slow.passed


def test_unsafe_commands_or_the_wrong_ending_fail_any_drill():
    events = [(2.05, "z_mod_off", "")]
    assert not judge(DEPTH, summary(events, limit_violations=2)).passed
    assert not judge(DEPTH, summary(events, non_finite_commands=1)).passed
    assert not judge(DEPTH, summary(events, max_speed_ratio=1.3)).passed
    assert not judge(DEPTH, summary(events, end_reason="aborted: hold")).passed
    aborts = Drill("link_lost_for_good", ("link:drop@2.0",), 2.0,
                   expect=(Reaction("abort", 6.0),), outcome="aborts")
    r = judge(aborts, summary([(7.1, "abort", "")], end_reason="aborted: safe hold"))
    assert r.passed
