"""End-effector mode: a frame task per gripper, through the same limits and smoothing."""

from __future__ import annotations

import mujoco
import numpy as np

from stack.executor import Executor, ExecutorConfig


def gripper_poses(model, q14) -> np.ndarray:
    """The ee action for joint vector q14: per arm [x y z rx ry rz gripper]."""
    d = mujoco.MjData(model)
    names = [model.joint(j).name for j in range(model.njnt)]
    for k, side in enumerate(("left", "right")):
        for i, n in enumerate(
            ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")
        ):
            d.qpos[model.jnt_qposadr[names.index(f"vx300s_{side}/{n}")]] = q14[7 * k + i]
    mujoco.mj_kinematics(model, d)
    out = np.zeros(14)
    for k, side in enumerate(("left", "right")):
        b = model.body(f"vx300s_{side}/gripper_link").id
        rv = np.zeros(3)
        mujoco.mju_quat2Vel(rv, d.xquat[b], 1.0)
        out[7 * k : 7 * k + 3] = d.xpos[b]
        out[7 * k + 3 : 7 * k + 6] = rv
        out[7 * k + 6] = q14[7 * k + 6]
    return out


def rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad) between two orientations given as rotation vectors."""
    qa, qb, qd = np.zeros(4), np.zeros(4), np.zeros(4)
    for q, rv in ((qa, a), (qb, b)):
        angle = np.linalg.norm(rv)
        mujoco.mju_axisAngle2Quat(q, rv / angle if angle > 0 else np.array([1.0, 0, 0]), angle)
    mujoco.mju_negQuat(qa, qa)
    mujoco.mju_mulQuat(qd, qa, qb)
    return float(2 * np.arccos(min(1.0, abs(qd[0]))))


def test_frame_targets_are_reached_within_the_limits(desc, arms_model):
    goal_q = np.asarray(desc.home, float).copy()
    goal_q[[0, 1, 4, 7, 8, 11]] += [0.3, 0.2, -0.2, -0.25, 0.15, 0.2]
    goal_q[[6, 13]] = 0.2
    goal = gripper_poses(arms_model, goal_q)
    start = gripper_poses(arms_model, desc.home)
    assert np.abs(goal - start)[[0, 1, 2, 7, 8, 9]].max() > 0.03  # a real move
    for arm in (slice(3, 6), slice(10, 13)):  # and a real turn of each gripper
        assert rotation_error(start[arm], goal[arm]) > 0.2

    ex = Executor(ExecutorConfig(mode="ee", strategy="open_loop", replan=50), desc, arms_model)
    ex.reset(desc.home)
    ex.add_chunk(np.tile(goal, (17, 1)).astype(np.float32), 0, 0)
    cmds = [ex.step(k, desc.home).q_command for k in range(150)]
    q = np.array(cmds)
    reached = gripper_poses(arms_model, q[-1])
    np.testing.assert_allclose(reached[[0, 1, 2, 7, 8, 9]], goal[[0, 1, 2, 7, 8, 9]], atol=5e-3)
    for arm in (slice(3, 6), slice(10, 13)):
        assert rotation_error(reached[arm], goal[arm]) < 0.02
    np.testing.assert_allclose(q[-1, [6, 13]], 0.2, atol=1e-6)
    v = np.abs(np.diff(q, axis=0)) / 0.02
    assert np.all(v <= np.asarray(desc.vmax) * ex.cfg.smoothing.velocity_scale * (1 + 1e-6))
    assert np.all(q >= desc.lo - 1e-9) and np.all(q <= desc.hi + 1e-9)
