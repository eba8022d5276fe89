"""The scripted fold expert: both arms pinch the near edge (one near corner each), carry it
over along an arc about the fold line, lay it on the far edge and let go.

How it grasps (DESIGN.md section 13, and the tuning notes in the README): the gripper
points straight down with its closing axis across the edge, pinch point 1 cm above the
table, fingers wide open, centred on the SECOND edge vertex in from the corner (the corner
vertex slips far more often). Closing drags the cloth's surface into the pinch; friction
alone holds it (no weld, no attachment).

How it moves: each arm follows a time-indexed Cartesian path of its pinch point (min-jerk
segments; the carry is an arc about the fold line, a little shorter than half the cloth's
depth so the folded half hangs slack and does not drag the rest along). The path is turned
into a joint trajectory once, when the episode starts, with mink's differential IK in small
steps under joint-range and joint-speed limits; `infer` only samples that trajectory. So
the expert is a function of time: an executor that smooths, blends and lags a few hundred
milliseconds still receives consistent targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mink
import numpy as np

from .. import scene

if TYPE_CHECKING:
    from .base import WorldView

# The pinch point on the gripper link's x axis: between the finger pads, 8 mm up from the
# finger tips (at 0.1537 m), so a pinch point 1 cm above the table leaves the tips 2 mm
# above it.
PINCH_OFFSET = 0.146
PINCH_SITES = tuple(f"{arm}/fold_pinch" for arm in scene.ARM_PREFIXES)
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class FoldMotion:
    """The expert's timing (s) and geometry (m). Defaults are the tuned values."""

    approach_s: float = 2.0  # home -> above the grasp point
    descend_s: float = 1.0
    settle_s: float = 0.3
    close_s: float = 0.6
    hold_s: float = 0.2
    carry_s: float = 3.5  # the arc over the fold line
    lay_s: float = 0.3
    open_s: float = 0.5
    retreat_s: float = 1.2
    rest_s: float = 1.0  # still at the end, so the cloth settles while the scorer watches
    hover: float = 0.08  # height of the approach point above the table
    pinch_height: float = 0.010  # pinch point above the table when closing
    grasp_open: float = scene.GRIPPER_OPEN
    release_height: float = 0.02
    release_offset: float = -0.02  # along the fold direction, from the far edge
    arc_slack: float = 0.01  # the arc's radius dips this much below half the depth
    retreat_height: float = 0.12
    max_joint_speed: float = 1.5  # rad/s, arm joints, in the plan

    @property
    def duration(self) -> float:
        return (
            self.approach_s
            + self.descend_s
            + self.settle_s
            + self.close_s
            + self.hold_s
            + self.carry_s
            + self.lay_s
            + self.open_s
            + self.retreat_s
            + self.rest_s
        )


def down_rot(closing_axis: np.ndarray) -> np.ndarray:
    """Gripper link pointing straight down (x = -z world), closing axis (link y) horizontal."""
    x = np.array([0.0, 0.0, -1.0])
    y = np.array([closing_axis[0], closing_axis[1], 0.0])
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def min_jerk(s: float) -> float:
    s = min(1.0, max(0.0, s))
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


@dataclass
class _Segment:
    t0: float
    t1: float
    p0: np.ndarray
    p1: np.ndarray
    g0: float
    g1: float
    arc: tuple[np.ndarray, np.ndarray, float] | None = None  # (centre, fold direction, slack)

    def at(self, t: float) -> tuple[np.ndarray, float]:
        s = min_jerk((t - self.t0) / (self.t1 - self.t0))
        grip = self.g0 + (self.g1 - self.g0) * s
        if self.arc is None:
            return self.p0 + (self.p1 - self.p0) * s, grip
        # An arc about the fold line, in the vertical plane of the fold direction: angle and
        # radius interpolate between the end points (the radius dips by `slack` mid-way).
        centre, fold, slack = self.arc
        (a0, b0), (a1, b1) = (
            (float(np.dot(p - centre, fold)), p[2] - centre[2]) for p in (self.p0, self.p1)
        )
        th0, th1 = math.atan2(b0, a0), math.atan2(b1, a1)
        r0, r1 = math.hypot(a0, b0), math.hypot(a1, b1)
        r = r0 + (r1 - r0) * s - slack * math.sin(math.pi * s)
        th = th0 + (th1 - th0) * s
        lin = self.p0 + (self.p1 - self.p0) * s  # the along-edge motion stays linear
        base = centre + (lin - centre) - fold * np.dot(lin - centre, fold)
        base[2] = centre[2]
        return base + fold * r * math.cos(th) + UP * r * math.sin(th), grip


class _ArmPath:
    """One arm's pinch-point path and gripper opening as functions of plan time."""

    def __init__(self, start: np.ndarray, start_rot: np.ndarray, grip: float, rot: np.ndarray):
        self.segments: list[_Segment] = []
        self.t, self.p, self.g = 0.0, start.copy(), float(grip)
        self.start_rot, self.rot = start_rot, rot  # orientation at the start, then throughout

    def to(self, duration: float, pos=None, grip=None, arc=None) -> _ArmPath:
        p1 = self.p if pos is None else np.asarray(pos, dtype=np.float64)
        g1 = self.g if grip is None else float(grip)
        self.segments.append(_Segment(self.t, self.t + duration, self.p, p1, self.g, g1, arc))
        self.t, self.p, self.g = self.t + duration, p1, g1
        return self

    def at(self, t: float) -> tuple[np.ndarray, float]:
        for seg in self.segments:
            if t <= seg.t1:
                return seg.at(t)
        return self.p, self.g


class FoldExpert:
    """The scripted expert bound to a fold world (see the module docstring)."""

    def __init__(self, world: WorldView, motion: FoldMotion | None = None, sample_dt: float = 0.02):
        self.world = world
        self.motion = motion or FoldMotion()
        self.sample_dt = sample_dt
        ranges = {
            name: (float(lo), float(hi))
            for name, lo, hi in zip(
                scene.JOINT_NAMES, world.joints.joint_lo, world.joints.joint_hi, strict=True
            )
            if not name.endswith("gripper")
        }
        spec = scene.arms_spec(joint_ranges=ranges)
        for arm, site in zip(scene.ARM_PREFIXES, PINCH_SITES, strict=True):
            spec.body(f"{arm}/gripper_link").add_site(name=site, pos=[PINCH_OFFSET, 0.0, 0.0])
        self.model = spec.compile()
        self.joints = scene.JointMap(self.model)
        self._plan_q: np.ndarray | None = None
        self._episode = -1  # the world episode the plan is for
        self._t0 = 0.0

    # --- the policy face -------------------------------------------------------------------
    def reset(self) -> None:
        self._plan_q = None

    def infer(self, obs: dict, horizon: int = 17, dt: float = 0.02) -> dict[str, np.ndarray]:
        now = self.world.time
        if self._plan_q is None or now < self._t0 or self.world.episode != self._episode:
            self.plan()  # a new episode (also when the world was reset without reset())
        t = now + dt * np.arange(horizon)
        return {"actions": self.at(t).astype(np.float32)}

    def at(self, t: np.ndarray | float) -> np.ndarray:
        """The planned 14-vector targets at sim time(s) t (held at both ends)."""
        q = self._plan_q
        u = np.clip((np.asarray(t, dtype=np.float64) - self._t0) / self.sample_dt, 0, len(q) - 1)
        i = np.minimum(np.floor(u).astype(int), len(q) - 2)
        w = (u - i)[..., None]
        return (1.0 - w) * q[i] + w * q[i + 1]

    @property
    def end_time(self) -> float:
        """Sim time at which the plan is complete (planning now, if no plan is current)."""
        current = self._plan_q is not None and self.world.episode == self._episode
        return (self._t0 if current else self.world.time) + self.motion.duration

    # --- planning --------------------------------------------------------------------------
    def plan(self) -> None:
        """Plan the whole fold from the present cloth and arm state (world ground truth)."""
        gt = self.world.ground_truth()
        self._episode = self.world.episode
        nx, ny = (int(v) for v in gt["cloth/grid"])
        verts = gt["cloth/vertices"].reshape(nx, ny, 3)
        q14 = self.world.qpos14()
        paths = self._paths(verts, self._pinch_poses(q14))
        self._t0 = self.world.time
        self._plan_q = self._follow(q14, paths)

    def _paths(self, verts: np.ndarray, starts) -> list[_ArmPath]:
        m = self.motion
        near, far = verts[:, 0], verts[:, -1]
        edge = near[-1, :2] - near[0, :2]
        edge /= np.linalg.norm(edge)
        fold = np.array([-edge[1], edge[0], 0.0])  # horizontal, from the near edge to the far
        z0 = scene.TABLE_CENTER[2] + scene.TABLE_HALF[2]
        paths = []
        # Left arm: the second vertex from the low-x corner; right arm: from the high-x one.
        # Each gripper's closing axis (link y) lies across the edge, turned the way its arm
        # reaches without winding the wrist: along the fold for the left arm, against it for
        # the right (flipping the right one made its grasp fail).
        for (start_pos, start_rot), i, sign in zip(
            starts, (1, len(near) - 2), (1.0, -1.0), strict=True
        ):
            rot = down_rot(sign * fold[:2])
            g = np.array([near[i, 0], near[i, 1], z0 + m.pinch_height])
            depth = float(np.dot(far[i, :2] - near[i, :2], fold[:2]))
            centre = g + fold * depth / 2
            release = g + fold * (depth + m.release_offset)
            release[2] = z0 + m.release_height
            hover = g + [0.0, 0.0, m.hover - m.pinch_height]
            path = _ArmPath(start_pos, start_rot, scene.GRIPPER_OPEN, rot)
            (
                path.to(m.approach_s, hover, m.grasp_open)
                .to(m.descend_s, g)
                .to(m.settle_s)
                .to(m.close_s, grip=scene.GRIPPER_CLOSED)
                .to(m.hold_s)
                .to(m.carry_s, release, arc=(centre, fold, m.arc_slack))
                .to(m.lay_s)
                .to(m.open_s, grip=m.grasp_open)
                .to(m.retreat_s, release + [0.0, 0.0, m.retreat_height])
                .to(m.rest_s)
            )
            paths.append(path)
        return paths

    def _qfull(self, q14: np.ndarray) -> np.ndarray:
        q = np.zeros(self.model.nq)
        q[self.joints.qpos] = q14
        q[self.joints.mirror_qpos] = -np.asarray(q14)[list(scene.GRIPPER_INDICES)]
        return q

    def _pinch_poses(self, q14: np.ndarray):
        config = mink.Configuration(self.model, self._qfull(q14))
        poses = []
        for site in PINCH_SITES:
            T = config.get_transform_frame_to_world(site, "site")
            poses.append((T.translation().copy(), T.rotation().as_matrix().copy()))
        return poses

    def _follow(self, q14: np.ndarray, paths: list[_ArmPath], iterations: int = 2) -> np.ndarray:
        """Joint trajectory (on the sample grid) that makes both pinch points follow paths."""
        m = self.motion
        model = self.model
        config = mink.Configuration(model, self._qfull(q14))
        tasks = [
            mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-2)
            for site in PINCH_SITES
        ]
        # A light pull to the home posture; stronger on forearm_roll, nearly redundant with
        # wrist_rotate when the gripper points down (else the two counter-rotate).
        cost = np.full(model.nv, 1e-3)
        cost[self.joints.qvel[[3, 10]]] = 0.05
        posture = mink.PostureTask(model, cost=cost)
        posture.set_target(self._qfull(scene.HOME_Q14))
        speeds = {
            model.joint(j).name: m.max_joint_speed
            for j in range(model.njnt)
            if "finger" not in model.joint(j).name
        }
        limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, speeds)]
        n = int(math.ceil(m.duration / self.sample_dt))
        step = self.sample_dt / iterations
        out = np.empty((n + 1, 14))
        out[0] = q14
        for k in range(1, n + 1):
            t = k * self.sample_dt
            grips = []
            for task, path in zip(tasks, paths, strict=True):
                pos, grip = path.at(t)
                task.set_target(
                    mink.SE3.from_rotation_and_translation(
                        mink.SO3.from_matrix(self._rot_at(path, t)), pos
                    )
                )
                grips.append(grip)
            for _ in range(iterations):
                v = mink.solve_ik(
                    config, [*tasks, posture], step, "daqp", damping=1e-3, limits=limits
                )
                config.integrate_inplace(v, step)
            q = config.q[self.joints.qpos].copy()
            q[list(scene.GRIPPER_INDICES)] = grips
            out[k] = q
        return out

    def _rot_at(self, path: _ArmPath, t: float) -> np.ndarray:
        """Orientation target: from the start orientation to pointing down during the
        approach (geodesic, min-jerk), then pointing down."""
        s = min_jerk(t / self.motion.approach_s)
        if s >= 1.0:
            return path.rot
        r0 = mink.SO3.from_matrix(path.start_rot)
        r1 = mink.SO3.from_matrix(path.rot)
        return (r0 @ mink.SO3.exp(s * (r0.inverse() @ r1).log())).as_matrix()
