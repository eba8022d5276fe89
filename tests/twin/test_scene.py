import mujoco
import numpy as np
import pytest

import twin
from twin import scene


def test_arms_model_layout():
    m = twin.arms_model()
    assert m.nu == 16 and m.nq == 16  # 2 x (6 arm joints + 2 finger slides)
    for cam in twin.CAMERAS:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, cam) >= 0
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.vis.quality.offsamples == 0
    assert not m.light_castshadow.any()
    # The wrist cameras ride on the gripper links (they turn with wrist_rotate).
    for side in ("left", "right"):
        cam = m.camera(f"cam_{side}_wrist")
        assert m.body(m.cam_bodyid[cam.id]).name == f"vx300s_{side}/gripper_link"


def test_arms_model_xml_compiles_standalone():
    m = mujoco.MjModel.from_xml_string(twin.arms_model_xml())
    assert m.nq == 16 and m.ncam == 3


def test_joint_range_override_reaches_joint_and_actuator():
    m = twin.arms_model(
        joint_ranges={"left_elbow": (-1.0, 1.0), "vx300s_right/wrist_angle": (-1.5, 1.7)}
    )
    assert tuple(m.jnt_range[m.joint("vx300s_left/elbow").id]) == (-1.0, 1.0)
    jm = scene.JointMap(m)
    assert jm.ctrl_lo[2] == -1.0 and jm.ctrl_hi[2] == 1.0
    assert jm.ctrl_lo[11] == -1.5 and jm.ctrl_hi[11] == 1.7


def test_gripper_range_override_mirrors_the_second_finger():
    m = twin.arms_model(joint_ranges={"left_gripper": (0.025, 0.05)})
    assert tuple(m.jnt_range[m.joint("vx300s_left/right_finger").id]) == (-0.05, -0.025)


@pytest.mark.parametrize(
    "ranges, word",
    [({"left_knee": (0, 1)}, "unknown joint"), ({"left_waist": (1.0, -1.0)}, "lo < hi")],
)
def test_bad_joint_ranges_are_one_clear_error(ranges, word):
    with pytest.raises(ValueError, match=word):
        twin.arms_model(joint_ranges=ranges)


def test_home_pose_is_inside_the_ranges():
    jm = scene.JointMap(twin.arms_model())
    assert np.all(jm.joint_lo <= twin.HOME_Q14) and np.all(jm.joint_hi >= twin.HOME_Q14)
