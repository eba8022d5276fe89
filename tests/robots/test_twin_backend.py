"""The twin backend's own face: ranges from the description, scripted policy, faults, clock."""

import numpy as np
import pytest

from robots.aloha.config import CameraConfig, RobotConfig, TwinConfig
from robots.aloha.description import GRIPPER_INDEX, load_description
from robots.aloha.errors import RobotError
from robots.aloha.twin_backend import TwinBackend

D = load_description()


@pytest.fixture
def robot():
    cfg = RobotConfig(
        backend="twin",
        twin=TwinConfig(camera=CameraConfig(width=24, height=16, rate_hz=50.0), scripted_horizon=8),
    )
    r = TwinBackend(cfg, task="pick_vegetables", seed=1)
    r.connect()
    yield r
    r.close()


def test_world_takes_the_description_ranges(robot):
    j = robot.world.joints
    native = D.native_ranges("twin")
    for i, name in enumerate(D.joint_names):
        assert (j.joint_lo[i], j.joint_hi[i]) == pytest.approx(native[name], abs=1e-12)
        assert (j.ctrl_lo[i], j.ctrl_hi[i]) == pytest.approx(native[name], abs=1e-12)


def test_gripper_units_map_both_ways(robot):
    q = D.home.copy()
    q[list(GRIPPER_INDEX)] = [0.0, 1.0]
    robot.command(q)
    np.testing.assert_allclose(robot.world.targets14()[[6, 13]], [0.021, 0.057], atol=1e-12)
    for _ in range(40):
        robot.advance(0.02)
    got = robot.read().qpos[[6, 13]]
    assert got[0] < 0.1 and got[1] > 0.9


def test_scripted_policy_face(robot):
    p = robot.scripted_policy()
    assert (p.name, p.action_dim, p.horizon, p.supports_guidance, p.image_size) == (
        "scripted",
        14,
        9,  # rows of a chunk (scripted_horizon + 1), as on every policy face
        False,
        None,
    )
    obs = robot.read().policy_input(robot.prompt)
    out = p.infer(obs, z_mod=1, seed=0)
    a = out["actions"]
    assert a.shape == (9, 14) and a.dtype == np.float32
    assert np.all((a[:, [6, 13]] >= 0) & (a[:, [6, 13]] <= 1))
    np.testing.assert_allclose(a[0], robot.read().qpos, atol=0.05)  # starts where the arms are


def test_clock_advances_in_physics_steps(robot):
    t0 = robot.now()
    robot.advance(0.02)
    assert robot.now() == pytest.approx(t0 + 0.02)
    with pytest.raises(RobotError, match="multiple of physics_dt"):
        robot.advance(0.003)


def test_faults_pass_to_the_sensor_layer(robot):
    class DropDepth:
        def apply(self, cam, stream, frame, stamp, t):
            if stream == "depth" and cam == "cam_high":
                return None, float("nan")
            return frame, stamp

    robot.add_fault(DropDepth())
    obs = robot.read()
    assert obs.cams["cam_high"].depth is None and obs.cams["cam_high"].rgb is not None
    assert obs.cams["cam_left_wrist"].depth is not None
    robot.reset(2)  # faults survive a new episode
    assert robot.read().cams["cam_high"].depth is None


def test_same_seed_same_observation():
    def first_obs(seed):
        cfg = RobotConfig(backend="twin", twin=TwinConfig(camera=CameraConfig(width=24, height=16)))
        r = TwinBackend(cfg, task="pick_vegetables", seed=seed)
        r.connect()
        obs = r.read()
        r.close()
        return obs

    a, b = first_obs(5), first_obs(5)
    np.testing.assert_array_equal(a.cams["cam_high"].rgb, b.cams["cam_high"].rgb)
    np.testing.assert_array_equal(a.cams["cam_high"].depth, b.cams["cam_high"].depth)


def test_config_errors_are_one_line():
    cfg = RobotConfig(backend="twin", control_hz=33.0)
    with pytest.raises(RobotError, match="not a multiple of twin.physics_dt"):
        TwinBackend(cfg)
    with pytest.raises(RobotError, match="unknown task"):
        TwinBackend(RobotConfig(backend="twin"), task="juggle").connect()
    with pytest.raises(RobotError, match="connect"):
        TwinBackend(RobotConfig(backend="twin")).read()


def test_make_backend_checks_task_params():
    from stack.errors import UserError
    from stack.setup.robots import load_robot_config, make_backend
    from stack.setup.run_config import TaskConfig

    cfg = load_robot_config("aloha_twin")
    task = TaskConfig(name="pick_vegetables", prompt="pick", episode_s=5.0)
    assert isinstance(make_backend(cfg, task, seed=2), TwinBackend)
    task.twin = {"bogus": 1}
    with pytest.raises(UserError, match="unknown key 'bogus'"):
        make_backend(cfg, task, seed=2)
