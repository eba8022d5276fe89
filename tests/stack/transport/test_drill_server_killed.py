"""The drill: the policy server is killed mid-episode -> safe hold, no limit violation;
restarted -> the episode resumes on the new server's chunks."""

from __future__ import annotations

import os
import time

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import ServerProcess  # noqa: E402

from stack.runtime.step import StepSubscriber  # noqa: E402
from stack.setup.assemble import prepare, run_one  # noqa: E402
from stack.transport.client import (  # noqa: E402
    PolicyTimeout,
    RemotePolicyError,
    connect_policy,
)

# the supervisor resumes after 0.5 s of health (25 steps), once a fresh chunk runs
KILL_AT, RESTART_AT, STEPS = 12, 30, 95


class KillAndRestart(StepSubscriber):
    """Kills the server at one control step and brings it back at another (simulated
    time, so the drill is the same however long the restart takes on the wall clock)."""

    def __init__(self, server: ServerProcess, client):
        self.server = server
        self.client = client
        self.chunks_after_restart = 0
        self._obs = None

    def on_step(self, rec):
        if rec.policy_input is not None:
            self._obs = rec.policy_input
        if rec.step == KILL_AT:
            self.server.kill()
        if rec.step == RESTART_AT:
            self.server.start()
            self._await_reconnect()
        if rec.chunk is not None and rec.chunk.obs_step >= RESTART_AT:
            self.chunks_after_restart += 1

    def _await_reconnect(self, limit_s: float = 60.0) -> None:
        """The client's zenoh session reconnects with a back-off in wall time; the loop's
        time stands still meanwhile, so the drill is the same however long that takes."""
        deadline = time.monotonic() + limit_s
        while time.monotonic() < deadline:
            try:
                self.client.infer(self._obs, z_mod=0, seed=0)
                return
            except (PolicyTimeout, RemotePolicyError):
                time.sleep(0.2)
        raise AssertionError(f"the client did not reach the restarted server in {limit_s} s")


@pytest.mark.slow
def test_killed_server_holds_then_resumes(endpoint):
    server = ServerProcess(endpoint, "--policy", "core_tiny").start(timeout_s=120)
    try:
        ctx = prepare(robot="aloha_twin", task="pick_vegetables", policy="core_tiny", faults=[],
                      overrides=[f"task.episode_s={STEPS / 50}", "task.settle_s=0"],
                      depth=True, realtime=False)
        ctx.policy = connect_policy(f"zenoh:{endpoint}/core_tiny", timeout_s=60.0)
        drill = KillAndRestart(server, ctx.policy)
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
