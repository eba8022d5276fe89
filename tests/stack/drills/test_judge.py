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


HOLD = Drill("frozen", ("rgb:cam_high:freeze@2-3",), 2.0,
             expect=(Reaction("safe_hold", 0.1), Reaction("resume", 2.0)))
RUN = {"steps": 200, "sim_time_s": 4.0}  # 20 ms steps


def test_a_hold_announced_must_hold_and_a_resume_must_let_go():
    events = ((2.1, "safe_hold"), (3.6, "resume"))
    held = [{"start": 2.1, "end": 3.6, "end_speed": 0.0}]
    assert judge(HOLD, summary(*events, holds=held, **RUN)).passed
    never = judge(HOLD, summary(*events, holds=[], **RUN))
    assert "safe_hold at 2.1 s, but the robot was not held then" in never.failures
    stuck = judge(HOLD, summary(*events, holds=[{"start": 2.1, "end": None, "end_speed": 0.0}],
                                **RUN))
    assert stuck.failures == ["resume at 3.6 s, but no hold of the robot ended then"]
    moving = judge(HOLD, summary(*events, holds=[{"start": 2.1, "end": 3.6, "end_speed": 0.4}],
                                 **RUN))
    assert "still moving at 0.400 rad/s" in moving.failures[0]


def test_an_abort_stops_the_episode_and_depth_stays_away_while_z_mod_is_0():
    d = Drill("gone", ("link:drop@2",), 2.0, expect=(Reaction("abort", 5.5),), outcome="aborts")
    ends = {"end_reason": "aborted: link lost", "holds": [{"start": 2.0, "end": None,
                                                           "end_speed": 0.0}]}
    stopped = summary((2.0, "safe_hold"), (7.0, "abort"), steps=351, sim_time_s=7.02, **ends)
    assert judge(d, stopped).passed, judge(d, stopped).failures
    ran_on = summary((2.0, "safe_hold"), (7.0, "abort"), steps=400, sim_time_s=8.0, **ends)
    assert "aborted at 7 s but ran on to 8 s" in judge(d, ran_on).failures
    leaked = judge(FLICKER, summary((2.0, "z_mod_off"), (4.04, "z_mod_on"), z_mod_switches=2,
                                    depth_requests_while_off=3, modality_routing_without_depth=5))
    assert [f.split(",")[0] for f in leaked.failures] == [
        "depth_requests_while_off = 3", "modality_routing_without_depth = 5"]
