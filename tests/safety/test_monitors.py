"""Each monitor detects its condition within its bound and stays quiet on healthy streams."""

from __future__ import annotations

import numpy as np
import pytest

from robots.aloha.interface import LinkHealth
from safety.config import JointsConfig, LinkConfig, SafetyConfig
from safety.joints import JointMonitor
from safety.layer import SafetyLayer
from safety.link import LinkMonitor
from safety.supervisor import ChunkStatus
from stack.faults.plan import FaultPlan
from tests.safety.streams import CAMS, DT, LOWER, UPPER, VMAX, Rig

T_FAULT = 1.0


def make_safety(cfg: SafetyConfig | None = None) -> SafetyLayer:
    s = SafetyLayer(cfg or SafetyConfig(), CAMS, CAMS, LOWER, UPPER, VMAX)
    s.check_chunk(0.0, np.zeros((17, 14), np.float32))  # a chunk is running: no watchdog
    return s


def run(rig: Rig, safety: SafetyLayer, steps: int, until=None):
    """Step the synthetic robot; returns (time of the first step where `until` held, log)."""
    log = []
    for k in range(steps):
        obs = rig.observe(k)
        d = safety.step(k * DT, obs, None, ChunkStatus(steps_left=10))
        log.append(d)
        if until is not None and until(d):
            return k * DT, log
    return None, log


def with_faults(specs: list[str], seed: int = 0, **rig_kw) -> Rig:
    rig = Rig(seed, **rig_kw)
    rig.faults = FaultPlan(specs, seed=seed).camera_injectors()
    return rig


def test_long_healthy_stream_raises_no_alarm():
    safety = make_safety()
    _, log = run(Rig(seed=3), safety, 2000)  # 40 s of a moving robot, noisy sensors
    assert safety.history == []
    assert all(d.z_mod == 1 and d.mode == "run" for d in log)
    assert all(h.ok for d in log for h in d.health.values())


def test_still_noise_free_scene_is_not_a_frozen_camera():
    # A rendered camera repeats its image bit for bit when nothing moves: no alarm.
    safety = make_safety()
    _, log = run(Rig(seed=1, moving=False, rgb_noise=0, depth_noise=0, holes=0), safety, 300)
    assert safety.history == []


@pytest.mark.parametrize("spec", [
    "depth:cam_high:drop", "depth:cam_left_wrist:holes=0.9", "depth:cam_high:holes=0.5",
    "depth:*:nan",
    "depth:cam_right_wrist:range", "depth:cam_high:noise=0.05", "depth:cam_high:flicker=0.2",
    "depth:cam_high:delay=0.3", "depth:*:nan=0.5",
])
def test_depth_failure_turns_z_mod_off_within_100_ms(spec):
    safety = make_safety()
    t, log = run(with_faults([f"{spec}@{T_FAULT}"]), safety, 150, until=lambda d: d.z_mod == 0)
    assert t is not None and T_FAULT <= t <= T_FAULT + 0.1 + 1e-9, t
    assert all(d.mode == "run" for d in log)  # depth lost: degrade, never hold
    first = [e for e in safety.history if e.t == t]
    assert first[0].kind == "depth_invalid" and first[-1].kind == "z_mod_off"


def test_frozen_depth_is_detected_while_the_arm_moves():
    safety = make_safety()
    t, _ = run(with_faults([f"depth:cam_left_wrist:freeze@{T_FAULT}"]), safety, 150,
               until=lambda d: d.z_mod == 0)
    assert t is not None and t - T_FAULT <= 0.3 + 2 / 30 + DT + 1e-9


def test_slight_depth_noise_is_no_failure():
    safety = make_safety()
    _, log = run(with_faults([f"depth:*:noise=0.003@{T_FAULT}"]), safety, 150)
    assert all(d.z_mod == 1 for d in log) and safety.history == []


@pytest.mark.parametrize("spec,kind,bound", [
    ("rgb:cam_high:drop", "rgb_stale", 0.1),
    ("rgb:cam_left_wrist:delay=0.3", "rgb_stale", 0.1),
    ("rgb:cam_right_wrist:black", "rgb_invalid", 0.04),
    ("rgb:*:flicker=0.2", "rgb_invalid", 0.04),
    ("rgb:cam_high:freeze", "rgb_frozen", 0.3 + 2 / 30 + DT),
])
def test_rgb_failure_holds_at_the_step_it_is_judged(spec, kind, bound):
    safety = make_safety()
    t, log = run(with_faults([f"{spec}@{T_FAULT}"]), safety, 150, until=lambda d: d.hold)
    assert t is not None and t - T_FAULT <= bound + 1e-9, t
    judged = [e for e in safety.history if e.kind == kind]
    hold = [e for e in safety.history if e.kind == "safe_hold"]
    assert judged and hold and hold[0].t == judged[0].t  # the same control step
    assert log[-1].z_mod == 1  # depth is fine: routing unaffected


def test_dropped_rgb_recovers_with_a_sensor_ok_event():
    safety = make_safety()
    run(with_faults(["rgb:cam_high:drop@1.0-1.5"]), safety, 150)
    kinds = [e.kind for e in safety.history]
    assert kinds[:2] == ["rgb_stale", "safe_hold"]
    assert "sensor_ok" in kinds and kinds[-1] == "resume"


# -- joints ---------------------------------------------------------------------------
def joint_monitor() -> JointMonitor:
    return JointMonitor(JointsConfig(), LOWER, UPPER, VMAX)


def smooth(k: int) -> np.ndarray:
    return 0.5 + 0.3 * np.sin(0.05 * k + np.arange(14))  # inside every range, grippers too


def test_joint_spike_is_flagged_once_and_the_next_reading_is_fine():
    mon = joint_monitor()
    states = []
    for k in range(100):
        q = smooth(k)
        if k == 50:
            q = q.copy()
            q[2] += 0.4
        states.append(mon.update(k * DT, q))
    assert [k for k, s in enumerate(states) if not s.ok] == [50]
    assert states[50].failed and "left_elbow" not in states[50].reason  # no names given
    assert "joint 2" in states[50].reason


@pytest.mark.parametrize("bad", ["nan", "inf", "range"])
def test_impossible_joint_readings_fail_at_once(bad):
    mon = joint_monitor()
    mon.update(0.0, smooth(0))
    q = smooth(1).copy()
    q[9] = {"nan": np.nan, "inf": np.inf, "range": UPPER[9] + 0.2}[bad]
    assert mon.update(DT, q).failed


def test_implausible_velocity_reading_fails():
    mon = joint_monitor()
    qvel = np.zeros(14)
    qvel[4] = 6 * VMAX[4]
    assert mon.update(0.0, smooth(0), qvel).failed


def test_fast_but_possible_motion_is_fine():
    mon = joint_monitor()
    q = np.zeros(14)
    for k in range(50):  # every joint at its velocity limit
        assert mon.update(k * DT, q).ok
        q = q + VMAX * DT * np.where(k < 25, 1, -1) * 0.99
        q = np.clip(q, LOWER, UPPER)


# -- link -----------------------------------------------------------------------------
def test_link_monitor():
    mon = LinkMonitor(LinkConfig(timeout_s=0.1))
    assert mon.update(1.0, 1.0, LinkHealth(True, 0.01)).ok
    down = mon.update(1.0, 1.0, LinkHealth(False, 0.5, "usb reset"))
    assert down.failed and "usb reset" in down.reason
    assert mon.update(1.0, 1.0, LinkHealth(True, 0.3)).failed  # no reply for too long
    assert mon.update(1.2, 1.0, None).failed  # no new joint reading


def test_the_robots_camera_period_sets_the_staleness_bound():
    # A 15 Hz camera: its healthy frames are up to 67 ms old, stale only past 167 ms.
    slow = SafetyLayer(SafetyConfig(), CAMS, CAMS, LOWER, UPPER, VMAX, camera_period_s=1 / 15)
    slow.check_chunk(0.0, np.zeros((17, 14), np.float32))
    rig = Rig(seed=2)
    for k in range(100):
        obs = rig.observe(k)
        for f in obs.cams.values():  # every other frame of the 30 Hz rig: 15 Hz
            tick = round(f.rgb_stamp * 30)
            f.rgb_stamp = f.depth_stamp = (tick - tick % 2) / 30
        slow.step(k * DT, obs, None, ChunkStatus(steps_left=10))
    assert slow.history == []
    fast = make_safety()
    assert fast.monitors._rgb["cam_high"].cfg.period_s == pytest.approx(1 / 30)
    assert slow.monitors._rgb["cam_high"].cfg.period_s == pytest.approx(1 / 15)


def test_a_joint_reading_from_the_future_is_a_broken_link():
    mon = LinkMonitor(LinkConfig(timeout_s=0.1))
    assert mon.update(1.0, 1.04, LinkHealth(True, 0.01)).ok  # within the clock tolerance
    lost = mon.update(1.0, 101.0, LinkHealth(True, 0.01))
    assert lost.failed and "in the future" in lost.reason


def test_a_frame_from_the_future_is_invalid_and_blocks_no_later_frame():
    from safety.camera import RgbMonitor
    from safety.config import RgbConfig

    rng = np.random.default_rng(0)
    mon = RgbMonitor("cam_high", RgbConfig(period_s=1 / 30))
    states = []
    for k in range(20):
        t = k / 30
        stamp = t + 100.0 if k == 5 else t  # one frame from a broken clock
        frame = rng.integers(0, 256, (64, 64, 3), dtype=np.uint8)
        states.append(mon.update(t, frame, stamp))
    assert states[5].failed and "in the future" in states[5].reason
    assert all(s.ok for s in states[12:])  # honest frames after it are judged, and fine
