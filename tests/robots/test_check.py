"""The URDF-vs-MJCF consistency check finds what differs, with its size, and nothing else."""

import math
from pathlib import Path

import mujoco
import pytest

from robots.aloha.check import gym_aloha_mjcf, run_check

LEGACY = Path(__file__).parent / "fixtures" / "vx300s_legacy_ros1.urdf"


@pytest.fixture(scope="module")
def legacy_report():
    return run_check(None, urdf=LEGACY, samples=6, seed=1)


def test_description_agrees_with_raw_gym_aloha():
    rep = run_check(None, samples=8)
    assert rep.ok, rep.format()
    text = " ".join(rep.notes)
    assert "velocity limits: the MJCF has none" in text
    assert "no equality" in text  # gym-aloha's two finger slides are not constrained


def test_description_agrees_with_the_twin_as_built():
    rep = run_check("twin", samples=8)
    assert rep.ok, rep.format()
    assert "as built" in rep.mjcf


def test_legacy_convention_shoulder_upper_limit(legacy_report):
    (m,) = legacy_report.find("range", "left_shoulder")
    assert m.size == pytest.approx(math.radians(101 - 72), abs=1e-4)  # MJCF rounds to 1e-5
    assert "upper limit differs" in m.detail
    assert legacy_report.find("actuator ctrlrange", "left_shoulder")


@pytest.mark.parametrize("side", ["left", "right"])
def test_legacy_convention_elbow_and_wrist_mirrored(legacy_report, side):
    (elbow,) = legacy_report.find("range", f"{side}_elbow")
    assert elbow.detail.startswith("mirrored")
    assert elbow.size == pytest.approx(math.radians(101 - 92), abs=1e-4)
    (wrist,) = legacy_report.find("range", f"{side}_wrist_angle")
    assert wrist.detail.startswith("nearly mirrored")
    for joint in ("elbow", "wrist_angle"):
        (axis,) = legacy_report.find("axis", f"{side}_{joint}")
        assert axis.size == pytest.approx(math.pi, abs=1e-4) and "reversed" in axis.detail
    assert not legacy_report.find("axis", f"{side}_shoulder")
    assert not legacy_report.find("range", f"{side}_waist")  # pi vs pi - 1e-5: within tolerance


def test_legacy_convention_frames_and_anchors(legacy_report):
    (waist,) = legacy_report.find("anchor", "left_waist")
    assert waist.size == pytest.approx(0.0003, abs=1e-9)  # 78.7 mm vs 79 mm
    (grip,) = legacy_report.find("frame position", "left/gripper_link")
    assert grip.size > 0.05 and len(grip.at) == 14
    (sh,) = legacy_report.find("frame position", "left/shoulder_link")
    assert sh.size == pytest.approx(0.0003, abs=1e-9)
    assert not legacy_report.find("frame orientation", "left/shoulder_link")
    assert not legacy_report.ok
    text = legacy_report.format()
    assert "mismatch(es) above tolerance" in text and "left_elbow" in text


def _edited_gym_aloha(tmp_path, edit) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(gym_aloha_mjcf()))
    edit(spec)
    return spec.compile()


def test_one_changed_range_is_exactly_one_mismatch_of_its_size(tmp_path):
    def edit(spec):
        spec.joint("vx300s_right/wrist_angle").range = [-1.8675, 2.0]

    rep = run_check(_edited_gym_aloha(tmp_path, edit), samples=4)
    assert [(m.what, m.name) for m in rep.mismatches] == [("range", "right_wrist_angle")]
    assert rep.mismatches[0].size == pytest.approx(math.radians(128) - 2.0, abs=1e-6)
    assert rep.mismatches[0]["what"] == "range"  # readable as a mapping too


def test_a_moved_link_shows_in_anchors_and_frames(tmp_path):
    def edit(spec):
        spec.body("vx300s_left/lower_forearm_link").pos = [0.21, 0, 0]  # forearm 1 cm longer

    rep = run_check(_edited_gym_aloha(tmp_path, edit), samples=4)
    (a,) = rep.find("anchor", "left_forearm_roll")
    assert a.size == pytest.approx(0.01, abs=1e-6)
    assert rep.find("frame position", "left/gripper_link")
    assert not rep.find("frame position", "right/gripper_link")
    assert not rep.find("frame position", "left/upper_forearm_link")


def test_a_missing_joint_is_reported(tmp_path):
    def edit(spec):
        spec.joint("vx300s_left/forearm_roll").name = "vx300s_left/forearm_twist"
        for act in spec.actuators:
            if act.target == "vx300s_left/forearm_roll":
                act.target = "vx300s_left/forearm_twist"

    rep = run_check(_edited_gym_aloha(tmp_path, edit), samples=2)
    assert [(m.what, m.name) for m in rep.mismatches] == [("missing joint", "left_forearm_roll")]


def test_bad_inputs_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        run_check(tmp_path / "nope.xml")
    with pytest.raises(ValueError, match="does not exist"):
        run_check(None, urdf=tmp_path / "nope.urdf")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ValueError, match="does not load"):
        run_check(bad)


def test_a_gripper_without_its_mirrored_finger_is_reported(tmp_path):
    def edit(spec):
        spec.joint("vx300s_right/right_finger").name = "vx300s_right/finger_b"
        for act in spec.actuators:
            if act.target == "vx300s_right/right_finger":
                act.target = "vx300s_right/finger_b"

    rep = run_check(_edited_gym_aloha(tmp_path, edit), samples=2)
    assert ("missing joint", "right_gripper_mirror") in [(m.what, m.name) for m in rep.mismatches]
    assert rep.find("frame position", "right/right_finger_link")  # that finger stays at 0
