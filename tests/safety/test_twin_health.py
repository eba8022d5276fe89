"""The monitors on the real twin: no false alarm while the expert works, and a depth
camera dropped at the twin's sensor layer turns z_mod off within 100 ms."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from robots.aloha.twin_backend import TwinBackend  # noqa: E402
from safety.config import SafetyConfig  # noqa: E402
from safety.layer import SafetyLayer  # noqa: E402
from safety.supervisor import ChunkStatus  # noqa: E402
from stack.faults.plan import FaultPlan  # noqa: E402


def test_twin_depth_drop_and_recovery_with_no_false_alarm():
    robot = TwinBackend(task="pick_vegetables", seed=1)
    robot.connect()
    try:
        for inj in FaultPlan(["depth:cam_high:drop@1.0-1.6"], seed=1).camera_injectors():
            robot.add_fault(inj)
        d = robot.description
        safety = SafetyLayer(SafetyConfig(), robot.cameras, robot.cameras, d.lo, d.hi, d.vmax,
                        joint_names=list(d.joint_names), camera_period_s=1 / 30)
        policy = robot.scripted_policy()
        zs, chunk, k0 = [], None, 0
        for k in range(130):
            obs = robot.read()
            if chunk is None or k - k0 >= 8:
                chunk, k0 = policy.infer(obs.policy_input(robot.prompt))["actions"], k
                assert safety.check_chunk(robot.now(), chunk).ok
            s = safety.step(robot.now(), obs, robot.link(), ChunkStatus(len(chunk) - (k - k0)))
            assert s.mode == "run", s.decision.causes
            zs.append(s.z_mod)
            robot.command(chunk[k - k0])
            robot.advance(robot.period)
        off = zs.index(0) * robot.period
        on = zs.index(1, zs.index(0)) * robot.period
        assert 1.0 <= off <= 1.1 + 1e-9
        assert on >= 1.6 + 0.5 - 1e-9 and all(zs[round(on / robot.period):])
        kinds = [e.kind for e in safety.history]
        assert kinds == ["depth_invalid", "z_mod_off", "sensor_ok", "z_mod_on"]
        assert all("cam_high/depth" in e.detail or e.kind == "z_mod_on" for e in safety.history)
    finally:
        robot.close()
