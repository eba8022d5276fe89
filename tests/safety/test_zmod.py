"""z_mod: off at once, on only after a window of continuous health, no flapping."""

from __future__ import annotations

from safety.config import ZModConfig
from safety.health import OK, HealthState
from safety.zmod import ZMod
from tests.safety.streams import CAMS, DT

BAD = HealthState("failed", 0.0, "share of valid depth pixels 0.2 (limit 0.6)", "holes")
MEH = HealthState("degraded", 0.5, "share of valid depth pixels 0.75 (ok above 0.85)", "holes")


def feed(z: ZMod, states, t0: float = 0.0):
    """states: one {cam: HealthState} per step; returns z per step and all events."""
    zs, events = [], []
    for k, st in enumerate(states):
        events += z.update(t0 + k * DT, st)
        zs.append(z.z)
    return zs, events


def all_cams(state):
    return dict.fromkeys(CAMS, state)


def test_off_at_once_on_after_the_window():
    z = ZMod(ZModConfig(on_after_s=0.5), CAMS)
    seq = [all_cams(OK)] * 10 + [{**all_cams(OK), "cam_high": BAD}] + [all_cams(OK)] * 40
    zs, events = feed(z, seq)
    assert zs[:10] == [1] * 10 and zs[10] == 0  # the very step it failed
    on = zs.index(1, 10)
    assert abs((on - 11) * DT - 0.5) < 1e-9  # healthy for exactly the window
    assert [e.kind for e in events] == ["z_mod_off", "z_mod_on"]
    assert "cam_high/depth" in events[0].detail


def test_flicker_does_not_flap_the_routing():
    z = ZMod(ZModConfig(on_after_s=0.5), CAMS)
    flicker = [all_cams(BAD if (k // 5) % 2 == 0 else OK) for k in range(150)]  # 0.1 s on/off
    zs, events = feed(z, [all_cams(OK)] * 5 + flicker + [all_cams(OK)] * 40)
    assert [e.kind for e in events] == ["z_mod_off", "z_mod_on"]
    assert sum(zs[5:155]) == 0  # off through the whole flicker


def test_degraded_depth_keeps_z_mod_but_does_not_count_towards_recovery():
    z = ZMod(ZModConfig(on_after_s=0.2), CAMS)
    zs, _ = feed(z, [all_cams(MEH)] * 20)
    assert zs == [1] * 20  # degraded is still usable
    zs, _ = feed(z, [all_cams(BAD)] + [all_cams(MEH)] * 30, t0=1.0)
    assert zs == [0] * 31  # but recovery needs full health


def test_any_rule_keeps_depth_from_the_healthy_cameras():
    z = ZMod(ZModConfig(require="any", on_after_s=0.5), CAMS)
    feed(z, [all_cams(OK), {**all_cams(OK), "cam_left_wrist": BAD}])
    assert z.z == 1 and z.usable == ["cam_high", "cam_right_wrist"]
    feed(z, [all_cams(BAD)], t0=1.0)
    assert z.z == 0 and z.usable == []


def test_unhealthy_at_start_and_disabled():
    z = ZMod(ZModConfig(), CAMS)
    zs, events = feed(z, [all_cams(BAD)])
    assert zs == [0] and events[0].kind == "z_mod_off" and "at start" in events[0].detail
    off = ZMod(ZModConfig(), CAMS, enabled=False)  # --no-depth, or a robot without depth
    zs, events = feed(off, [all_cams(OK)] * 5)
    assert zs == [0] * 5 and events == []


def test_depth_flicker_at_the_sensor_switches_z_mod_twice_at_most():
    from tests.safety.test_monitors import make_safety, run, with_faults

    safety = make_safety()
    _, log = run(with_faults(["depth:cam_high:flicker=0.1@1.0-3.0"]), safety, 200)
    zs = [d.z_mod for d in log]
    switches = sum(a != b for a, b in zip(zs[:-1], zs[1:], strict=True))
    assert switches == 2 and zs[-1] == 1
    # The stream's own events do not flicker either: one failure, one recovery.
    assert [e.kind for e in safety.history] == ["depth_invalid", "z_mod_off", "sensor_ok",
                                                "z_mod_on"]
    assert zs.index(0) * DT <= 1.0 + 0.1 + 1e-9
