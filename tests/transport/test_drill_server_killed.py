"""The drill: the policy server is killed mid-episode -> safe hold, no limit violation;
restarted -> the episode resumes on the new server's chunks."""

from __future__ import annotations

import os

import pytest

pytest.importorskip("policy")
os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import ServerProcess  # noqa: E402

from stack.assemble import prepare, run_one  # noqa: E402
from stack.step import StepSubscriber  # noqa: E402
from stack.transport.client import connect_policy  # noqa: E402

# the supervisor resumes after 0.5 s of health (25 steps), once a fresh chunk runs
KILL_AT, RESTART_AT, STEPS = 12, 30, 95


class KillAndRestart(StepSubscriber):
    """Kills the server at one control step and brings it back at another (simulated
    time, so the drill is the same however long the restart takes on the wall clock)."""

    def __init__(self, server: ServerProcess):
        self.server = server
        self.chunks_after_restart = 0

    def on_step(self, rec):
        if rec.step == KILL_AT:
            self.server.kill()
        if rec.step == RESTART_AT:
            self.server.start()
        if rec.chunk is not None and rec.chunk.obs_step >= RESTART_AT:
            self.chunks_after_restart += 1


@pytest.mark.slow
def test_killed_server_holds_then_resumes(endpoint):
    server = ServerProcess(endpoint, "--policy", "core_tiny").start(timeout_s=120)
    try:
        ctx = prepare(robot="aloha_twin", task="pick_vegetables", policy="core_tiny", faults=[],
                      overrides=[f"task.episode_s={STEPS / 50}", "task.settle_s=0"],
                      depth=True, realtime=False)
        ctx.policy = connect_policy(f"zenoh:{endpoint}/core_tiny", timeout_s=60.0)
        drill = KillAndRestart(server)
        summary = run_one(ctx, 0, None, record=False, progress_desc=None, subscribers=[drill])
        ctx.policy.close()
    finally:
        server.kill()
    kinds = [(e["t"], e["kind"]) for e in summary["safety_events"]]
    holds = [t for t, k in kinds if k == "safe_hold"]
    resumes = [t for t, k in kinds if k == "resume"]
    assert holds and KILL_AT / 50 <= holds[0] < RESTART_AT / 50, kinds
    assert resumes and resumes[-1] >= RESTART_AT / 50, (kinds[-8:], drill.chunks_after_restart)
    assert any(k == "policy_unavailable" for _, k in kinds)
    assert summary["limit_violations"] == 0 and summary["non_finite_commands"] == 0
    assert drill.chunks_after_restart >= 1
    assert summary["steps"] == STEPS
