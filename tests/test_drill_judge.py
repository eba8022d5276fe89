"""The judge's windows added for the catalog: lower bounds, a fault's end, exact counts,
summary fields and false alarms before the fault."""

from safety.drill import Drill, Reaction, judge

CLEAN = {"end_reason": "time limit", "limit_violations": 0, "non_finite_commands": 0,
         "max_speed_ratio": 0.5}


def summary(*events, **kw):
    return {**CLEAN, "safety_events": [{"t": t, "kind": k, "detail": ""} for t, k in events],
            **kw}


FLICKER = Drill("flicker", ("depth:cam_high:flicker=0.1@2-3.5",), 2.0,
                expect=(Reaction("z_mod_off", 0.1),
                        Reaction("z_mod_on", 0.7, not_before_s=0.5, since_t=3.5)),
                counts=(("z_mod_on", 1),), summary=(("z_mod_switches", 2),))


def test_hysteresis_window_counts_and_switches():
    ok = judge(FLICKER, summary((2.0, "z_mod_off"), (4.04, "z_mod_on"), z_mod_switches=2))
    assert ok.passed, ok.failures
    assert ok.measured["z_mod_on_ms_after_3.5s"] == 540.0 and ok.measured["z_mod_on_count"] == 1
    early = judge(FLICKER, summary((2.0, "z_mod_off"), (3.7, "z_mod_on"), z_mod_switches=2))
    assert not early.passed and "sooner than 500 ms" in early.failures[0]
    flapped = judge(FLICKER, summary((2.0, "z_mod_off"), (2.3, "z_mod_on"), (2.4, "z_mod_off"),
                                     (4.04, "z_mod_on"), z_mod_switches=4))
    assert not flapped.passed
    assert any("2 z_mod_on event(s), expected exactly 1" in f for f in flapped.failures)
    assert any("z_mod_switches = 4, expected 2" in f for f in flapped.failures)


def test_an_alarm_before_the_fault_is_a_false_alarm():
    d = Drill("link", ("link:drop@2",), 2.0, expect=(Reaction("link_lost", 0.02),))
    r = judge(d, summary((0.5, "depth_invalid"), (0.5, "z_mod_off"), (2.0, "link_lost")))
    assert not r.passed and r.measured["false_alarms"] == 2
    assert "alarm(s) before the fault" in r.failures[0]
    quiet = judge(d, summary((0.5, "collision_margin"), (1.0, "sensor_ok"), (2.0, "link_lost")))
    assert quiet.passed, quiet.failures
