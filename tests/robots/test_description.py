"""The ALOHA description: URDF numbers, units, gripper mappings, FK."""

import math

import numpy as np
import pytest

from robots.aloha.description import (
    DEFAULT_YAML,
    JOINT_NAMES,
    AlohaDescription,
    DescriptionConfig,
    GripperMapConfig,
    check_command,
    load_description,
)
from robots.aloha.errors import RobotError

D = load_description()


def test_joint_vector_follows_design_section_4():
    assert D.joint_names == JOINT_NAMES
    assert JOINT_NAMES[:7] == (
        "left_waist",
        "left_shoulder",
        "left_elbow",
        "left_forearm_roll",
        "left_wrist_angle",
        "left_wrist_rotate",
        "left_gripper",
    )
    assert JOINT_NAMES[7:] == tuple(n.replace("left_", "right_") for n in JOINT_NAMES[:7])
    assert list(D.urdf.actuated_joint_names) == list(JOINT_NAMES)
    assert D.cameras == ("cam_high", "cam_left_wrist", "cam_right_wrist")
    assert D.control_hz == 50.0 and D.dt == pytest.approx(0.02)


def test_ranges_and_velocities_are_the_vendors():
    deg = np.degrees
    left = slice(0, 6)
    assert deg(D.lo[left])[1:3].round(3).tolist() == [-106.0, -101.0]
    assert deg(D.hi[left])[1:3].round(3).tolist() == [72.0, 92.0]
    assert deg(D.lo[4]) == pytest.approx(-107) and deg(D.hi[4]) == pytest.approx(128)
    assert D.hi[0] == pytest.approx(math.pi - 1e-5)
    np.testing.assert_array_equal(D.lo, np.r_[D.lo[:7], D.lo[:7]])  # both arms alike
    assert D.lo[6] == 0.0 and D.hi[6] == 1.0  # grippers normalized
    np.testing.assert_allclose(D.vmax[list(D.arm_index)], math.pi)
    assert D.vmax[6] == pytest.approx(1.0 / 0.036)  # 1 m/s fingers over a 36 mm stroke
    assert np.all(D.amax > 0) and np.all(D.jmax > D.amax)
    assert np.all((D.home >= D.lo) & (D.home <= D.hi))


def test_axes_are_the_vendors():
    y, z, x = [0, 1, 0], [0, 0, 1], [1, 0, 0]
    expected = [z, y, y, x, y, x, y]
    np.testing.assert_array_equal(D.axes, np.array(expected * 2, dtype=float))


@pytest.mark.parametrize(
    ("backend", "closed", "opened"),
    [("twin", 0.021, 0.057), ("real", -0.6213, 1.4910), ("urdf", 0.021, 0.057)],
)
def test_gripper_mapping_per_backend(backend, closed, opened):
    g = D.gripper(backend)
    assert g.normalize(closed) == pytest.approx(0.0)
    assert g.normalize(opened) == pytest.approx(1.0)
    assert g.denormalize(0.25) == pytest.approx(closed + 0.25 * (opened - closed))
    q = D.home.copy()
    q[6], q[13] = 0.3, 0.8
    native = D.to_native(q, backend)
    np.testing.assert_array_equal(native[list(D.arm_index)], q[list(D.arm_index)])
    np.testing.assert_allclose(D.from_native(native, backend), q, atol=1e-12)


def test_unknown_backend_names_the_fix():
    with pytest.raises(ValueError, match="grippers.piper"):
        D.gripper("piper")


def test_native_ranges_feed_the_twin():
    r = D.native_ranges("twin")
    assert set(r) == set(JOINT_NAMES)
    assert r["left_gripper"] == pytest.approx((0.021, 0.057))
    assert r["right_elbow"] == pytest.approx((math.radians(-101), math.radians(92)))


def test_gripper_frames_at_zero_follow_the_link_lengths():
    poses = D.gripper_poses(np.zeros(14))
    reach = 0.05955 + 0.2 + 0.1 + 0.069744 + 0.0687 + 0.0385  # shoulder .. pinch point
    height = 0.079 + 0.04805 + 0.3
    np.testing.assert_allclose(poses["left"][:3, 3], [-0.469 + reach, 0.5, height], atol=1e-9)
    np.testing.assert_allclose(poses["right"][:3, 3], [0.469 - reach, 0.5, height], atol=1e-6)
    # the right arm faces the left one: its gripper points along -x
    np.testing.assert_allclose(poses["right"][:3, 0], [-1, 0, 0], atol=1e-6)


def test_gripper_frames_move_with_the_shoulder():
    q = np.zeros(14)
    q[1] = 0.5  # left shoulder tips forward: the gripper drops
    left = D.gripper_poses(q)["left"][:3, 3]
    assert left[2] < 0.42705 - 0.1
    np.testing.assert_allclose(D.gripper_poses(q)["right"][:3, 3][2], 0.42705, atol=1e-9)


def test_check_command_rejects_nan_and_shape():
    with pytest.raises(ValueError, match="NaN/Inf at joints \\[3\\]"):
        q = np.zeros(14)
        q[3] = np.nan
        check_command(q)
    with pytest.raises(ValueError, match="shape"):
        check_command(np.zeros(13))


def _cfg(**kw):
    table = dict.fromkeys(
        ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper"),
        1.0,
    )
    base = dict(
        home=dict(table, gripper=0.5),
        amax=dict(table),
        jmax=dict(table),
        grippers={"twin": GripperMapConfig("m", 0.021, 0.057)},
    )
    base.update(kw)
    return DescriptionConfig(**base)


def test_bad_descriptions_are_one_clear_error():
    with pytest.raises(ValueError, match="home pose is outside"):
        AlohaDescription(_cfg(home=dict(_cfg().home, shoulder=2.0)))
    with pytest.raises(ValueError, match="missing \\['gripper'\\]"):
        table = dict(_cfg().amax)
        del table["gripper"]
        AlohaDescription(_cfg(amax=table))
    with pytest.raises(ValueError, match="closed and open must differ"):
        AlohaDescription(_cfg(grippers={"twin": GripperMapConfig("m", 0.03, 0.03)}))
    with pytest.raises(ValueError, match="positive"):
        AlohaDescription(_cfg(jmax=dict(_cfg().jmax, elbow=0.0)))


def test_description_yaml_is_validated(tmp_path):
    bad = tmp_path / "d.yaml"
    bad.write_text("home: {}\namax: {}\njmax: {}\ngrippers: {}\ncolour: red\n")
    with pytest.raises(RobotError, match="unknown key 'colour'"):
        load_description(bad)
    bad.write_text(DEFAULT_YAML.read_text().replace("waist: 8.0", "waist: fast"))
    with pytest.raises(RobotError, match="'amax.waist' must be a number, got 'fast'"):
        load_description(bad)
    bad.write_text("home: [1, 2\n")
    with pytest.raises(RobotError, match="not valid YAML"):
        load_description(bad)


def test_layers_that_cannot_import_the_description_spell_its_names():
    """The joint order and camera names have one home (robots/aloha/description.py);
    twin/ and policy/ may not import it, so their copies are checked here."""
    import policy.configs
    import twin.scene
    from robots.aloha import description

    assert twin.scene.CAMERAS == description.CAMERAS
    assert policy.configs.ALOHA_CAMERAS == description.CAMERAS
    assert tuple(twin.scene.JOINT_NAMES) == description.JOINT_NAMES
