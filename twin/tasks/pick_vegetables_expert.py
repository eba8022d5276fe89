"""The scripted expert of pick_vegetables: the left arm moves the cucumber, the right arm the
eggplant, each from above: approach, descend, close, lift, carry, lower, release, retreat.

The whole episode is planned once (at the first `infer` after a reset) from ground truth, as
a time-indexed joint trajectory (twin.motion); `infer` samples it. The right arm grasps while
the left one carries, and carries only once the left arm has left the plate.
"""

from __future__ import annotations

import numpy as np

from .. import scene
from ..motion import CartesianPlanner, JointTrajectory, Pose, Segment, down_rot

APPROACH_HEIGHT = 0.10  # pre-grasp TCP height above the vegetable's centre (m)
GRASP_OFFSET = 0.008  # TCP above the vegetable's centre at the grasp: finger tips clear the tray
CARRY_HEIGHT = 0.20  # TCP height while carrying (clears the basket walls)
PLACE_CLEARANCE = 0.006  # vegetable bottom above the plate when released
CLOSED = scene.GRIPPER_CLOSED
OPEN = scene.GRIPPER_OPEN


def _yaw_of(quat_wxyz: np.ndarray) -> float:
    w, x, y, z = quat_wxyz
    # Direction of the body's x axis (the vegetable's long axis) projected on the table.
    return float(np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z)))


def _closing_yaw(axis_yaw: float, current_rot: np.ndarray) -> float:
    """Closing axis across the long axis, of the two such directions the one nearer the
    gripper's present closing axis (so the wrist turns least)."""
    cand = axis_yaw + np.pi / 2
    cur = current_rot[:, 1]
    if np.cos(cand) * cur[0] + np.sin(cand) * cur[1] < 0:
        cand += np.pi
    return float(np.arctan2(np.sin(cand), np.cos(cand)))


class PickVegetablesExpert:
    def __init__(self, world):
        self.world = world
        self.planner = CartesianPlanner(joint_ranges=world.joint_ranges)
        self.plan: JointTrajectory | None = None
        self._episode = world.episode

    def reset(self) -> None:
        self.plan = None

    def _current_plan(self) -> JointTrajectory:
        # Replan after a world reset even if nobody called reset() on the expert.
        if self.plan is None or self._episode != self.world.episode:
            self.plan, self._episode = self._make_plan(), self.world.episode
        return self.plan

    def _pick_and_place(self, veg: str, place_xy, radius: float, home: Pose):
        gt = self.world.ground_truth()
        pose = gt[f"objects/{veg}/pose"]
        c, yaw = pose[:3], _yaw_of(pose[3:])
        grasp_rot = down_rot(_closing_yaw(yaw, home.rot))
        place_rot = down_rot(_closing_yaw(0.0, home.rot))  # long axis along x on the plate
        at = lambda xy, z, rot: Pose(np.array([xy[0], xy[1], z]), rot)  # noqa: E731
        place_z = (
            gt["objects/plate/pose"][2]
            + self.world.task.params.plate_thickness
            + radius
            + PLACE_CLEARANCE
            + GRASP_OFFSET
        )
        return (
            [
                Segment(3.0, at(c[:2], c[2] + APPROACH_HEIGHT, grasp_rot), OPEN),
                Segment(1.2, at(c[:2], c[2] + GRASP_OFFSET, grasp_rot)),
                Segment(0.6, grip=CLOSED),
                Segment(0.3),  # let the grip settle before lifting
                Segment(1.0, at(c[:2], CARRY_HEIGHT, grasp_rot)),
            ],
            [
                Segment(2.2, at(place_xy, CARRY_HEIGHT, place_rot)),
                Segment(1.2, at(place_xy, place_z, place_rot)),
                Segment(0.3),
                Segment(0.5, grip=OPEN),
                Segment(0.3),
                Segment(0.8, at(place_xy, CARRY_HEIGHT, place_rot)),
                Segment(3.0, home),
            ],
        )

    def _make_plan(self) -> JointTrajectory:
        w = self.world
        q0 = w.qpos14()
        homes = self.planner.tcp_poses(scene.HOME_Q14)
        gt = w.ground_truth()
        plate = gt["objects/plate/pose"][:2]
        p = w.task.params
        left_pick, left_place = self._pick_and_place(
            "cucumber", plate + [0.0, 0.03], p.cucumber_radius, homes[0]
        )
        right_pick, right_place = self._pick_and_place(
            "eggplant", plate + [0.0, -0.03], p.eggplant_radii[2], homes[1]
        )
        left = left_pick + left_place
        t_left_clear = sum(s.duration for s in left[:-1])  # left arm has risen off the plate
        t_right_pick = sum(s.duration for s in right_pick)
        # The right arm starts so that its pick ends when the left arm is clear of the plate.
        right = [Segment(max(0.1, t_left_clear - t_right_pick))] + right_pick + right_place
        return self.planner.plan(q0, (left, right), t0=w.time)

    def infer(self, obs: dict | None = None, horizon: int = 17, dt: float = 0.02) -> dict:
        t = self.world.time + dt * np.arange(horizon)
        return {"actions": self._current_plan().at(t).astype(np.float32)}

    @property
    def end_time(self) -> float:
        """Sim time at which the plan is complete (plans on first call)."""
        return self._current_plan().end_time
