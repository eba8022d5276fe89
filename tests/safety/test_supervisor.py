"""Every reaction path of the supervisor: hold, resume, abort, watchdog, NaN chunk, e-stop."""

from __future__ import annotations

import numpy as np
import pytest

from safety.config import SupervisorConfig
from safety.health import OK, HealthState
from safety.supervisor import ChunkStatus, Supervisor
from tests.safety.streams import CAMS, DT

STALE = HealthState("failed", 0.0, "newest frame age 0.1 s (limit 0.0833 s)", "stale")
MEH = HealthState("degraded", 0.5, "newest frame age 0.06 s (ok below 0.05 s)", "stale")
LOST = HealthState("failed", 0.0, "robot link down", "lost")
GOOD_CHUNK = np.zeros((17, 14), np.float32)
RUNNING = ChunkStatus(steps_left=10)


class Drive:
    """Feeds a supervisor step by step and keeps what it decided."""

    def __init__(self, **cfg):
        self.sup = Supervisor(SupervisorConfig(**cfg))
        self.k = 0
        self.log = []
        self.events = []

    @property
    def t(self):
        return self.k * DT

    def chunk(self, actions=GOOD_CHUNK):
        c = self.sup.check_chunk(self.t, actions)
        self.events += c.events
        return c

    def step(self, n=1, rgb=OK, joints=OK, link=OK, chunk=RUNNING, cam="cam_high"):
        for _ in range(n):
            rgbs = {**dict.fromkeys(CAMS, OK), cam: rgb}
            d = self.sup.step(self.t, rgbs, joints, link, chunk)
            self.log.append(d)
            self.events += d.events
            self.k += 1
        return self.log[-1]

    def kinds(self):
        return [e.kind for e in self.events]


def started(**cfg) -> Drive:
    d = Drive(**cfg)
    d.chunk()
    d.step(5)
    return d


def test_rgb_failure_holds_at_once_and_resumes_after_the_window():
    d = started(resume_after_s=0.5)
    assert d.step(rgb=STALE).mode == "hold"
    assert d.kinds() == ["safe_hold"] and "rgb:cam_high" in d.events[0].detail
    d.step(10, rgb=MEH)  # degraded is not recovered: the window has not begun
    modes = [d.step().mode for _ in range(30)]
    resumed_at = modes.index("run")
    assert resumed_at == 25  # 0.5 s of full health
    assert d.log[-30 + resumed_at].resumed and d.kinds()[-1] == "resume"


def test_after_resume_it_waits_for_a_fresh_chunk_without_a_watchdog():
    d = started(resume_after_s=0.1, first_chunk_timeout_s=1.0)
    d.step(rgb=STALE)
    d.step(10)
    assert d.kinds()[-1] == "resume"
    # The loop dropped the old chunk and asked for a fresh one: nothing to run meanwhile.
    d.step(20, chunk=ChunkStatus(steps_left=0, pending_since=d.t))
    assert d.log[-1].mode == "run" and "watchdog" not in d.kinds()
    d.step(40, chunk=ChunkStatus(steps_left=0, pending_since=d.t))
    assert d.log[-1].mode == "abort" and "no valid chunk" in d.log[-1].abort_reason


def test_hold_without_recovery_aborts_with_the_reason():
    d = started(abort_after_s=1.0)
    d.step(60, link=LOST)
    assert d.log[-1].mode == "abort"
    assert d.kinds() == ["safe_hold", "abort"]
    assert "link: robot link down" in d.log[-1].abort_reason
    assert d.step(5).mode == "abort"  # final, even when healthy again


def test_watchdog_when_the_chunk_runs_out_before_the_next_arrives():
    d = started(resume_after_s=0.1)
    d.step(3, chunk=ChunkStatus(steps_left=2, pending_since=0.0))
    assert d.log[-1].mode == "run"
    dec = d.step(chunk=ChunkStatus(steps_left=0, pending_since=0.0))
    assert dec.mode == "hold" and dec.probe_policy
    assert d.kinds() == ["watchdog", "safe_hold"] and "pending for" in d.events[0].detail
    d.step(20, chunk=ChunkStatus(steps_left=0, pending_since=0.0))
    assert d.log[-1].mode == "hold"  # no chunk, no recovery
    d.chunk()  # the stalled request finally answers
    d.step(6, chunk=ChunkStatus(steps_left=0))
    assert d.kinds()[-1] == "resume" and d.log[-1].mode == "run"


def test_no_watchdog_before_the_first_chunk_but_a_timeout():
    d = Drive(first_chunk_timeout_s=0.5)
    d.step(20, chunk=ChunkStatus(steps_left=None, pending_since=0.0))
    assert d.kinds() == []
    d.step(10, chunk=ChunkStatus(steps_left=None, pending_since=0.0))
    assert d.log[-1].mode == "abort"


@pytest.mark.parametrize("bad", ["nan", "inf", "shape"])
def test_a_chunk_with_nan_is_rejected_and_holds_at_once(bad):
    d = started(resume_after_s=0.1)
    a = GOOD_CHUNK.copy()
    if bad == "shape":
        a = a[0]
    else:
        a[3, 4] = np.nan if bad == "nan" else np.inf
    c = d.chunk(a)
    assert not c.ok and d.sup.mode == "hold"  # before the step: this step already holds
    assert d.kinds() == ["policy_nan", "safe_hold"]
    assert d.step().probe_policy  # keep asking: only a good chunk clears it
    d.step(10)
    assert d.log[-1].mode == "hold"
    assert d.chunk().ok
    d.step(6)
    assert d.log[-1].mode == "run" and d.kinds()[-1] == "resume"


def test_implausible_joints_hold():
    d = started()
    bad = HealthState("failed", 0.0, "left_elbow jumped", "implausible")
    assert d.step(joints=bad).mode == "hold"
    assert "joints" in d.log[-1].causes


def test_two_causes_need_both_to_clear():
    d = started(resume_after_s=0.1)
    d.step(rgb=STALE, link=LOST)
    d.step(20, link=LOST)
    assert d.log[-1].mode == "hold" and list(d.log[-1].causes) == ["link"]
    d.step(6)
    assert d.log[-1].mode == "run"


def test_estop_latches_until_cleared_then_holds_before_resuming():
    d = started(resume_after_s=0.2)
    d.events += d.sup.estop(d.t, "operator pressed the e-stop")
    for _ in range(20):
        assert d.step().mode == "estop"
    d.events += d.sup.clear_estop(d.t)
    assert d.step().mode == "hold"
    d.step(10)
    assert d.log[-1].mode == "run"
    assert d.kinds() == ["estop", "estop_cleared", "resume"]


def test_a_hold_recovering_at_the_abort_limit_may_still_resume():
    d = started(abort_after_s=1.0, resume_after_s=0.5)
    d.step(45, link=LOST)  # 0.9 s of hold, then healthy: the window ends past 1.0 s
    d.step(30)
    assert d.kinds() == ["safe_hold", "resume"] and d.log[-1].mode == "run"
