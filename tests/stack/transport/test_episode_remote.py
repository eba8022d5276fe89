"""An episode with the policy in another process sends the robot the very commands the
same episode sends with the policy in-process (same seed; RTC-guided chunks included)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from stack.runtime.step import StepSubscriber  # noqa: E402
from stack.setup.assemble import prepare, run_one  # noqa: E402
from stack.transport.client import connect_policy  # noqa: E402


class Commands(StepSubscriber):
    def __init__(self):
        self.q, self.chunks = [], []

    def on_step(self, rec):
        self.q.append(rec.q_command.copy())
        if rec.chunk is not None:
            self.chunks.append(rec.chunk.actions.copy())


def episode(remote_spec: str | None) -> Commands:
    ctx = prepare(robot="aloha_twin", task="pick_vegetables", policy="core_tiny", faults=[],
                  overrides=["task.episode_s=0.3", "task.settle_s=0", "executor.strategy=rtc"],
                  depth=True, realtime=False)
    if remote_spec:
        # a generous deadline: this checks equality, not speed, on a busy machine
        ctx.policy = connect_policy(remote_spec, timeout_s=120.0)
    rec = Commands()
    run_one(ctx, 3, None, record=False, progress_desc=None, subscribers=[rec])
    if remote_spec:
        ctx.policy.close()
    return rec


@pytest.mark.slow
def test_remote_episode_sends_the_same_commands(served_core_tiny):
    local = episode(None)
    remote = episode(f"zenoh:{served_core_tiny}/core_tiny")
    assert len(local.q) == len(remote.q) == 15 and len(local.chunks) >= 1
    assert len(local.chunks) == len(remote.chunks)
    for a, b in zip(local.chunks, remote.chunks, strict=True):
        assert a.tobytes() == b.tobytes()
    for a, b in zip(local.q, remote.q, strict=True):
        assert a.tobytes() == b.tobytes()
    assert not np.allclose(local.q[0], local.q[-1])  # the arms did move
