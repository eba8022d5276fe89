"""The mink limits filter: one differential-IK step per control step.

From the blended target, a posture task (or a frame task per gripper in `ee`
mode) asks for the whole step at once; mink's ConfigurationLimit (ranges less a
margin), VelocityLimit (the description's vmax, scaled) and CollisionAvoidanceLimit
(left arm vs right arm with one margin, each arm vs the table with another) cut it to
what is allowed, solved as one QP with daqp (in joint mode the posture task's
identity Hessian lets the range and velocity rows go in as simple bounds). The filter
integrates its own limited path (a reference the smoother then follows), so a target
far away is approached at the velocity bound instead of being jumped to.

Grippers are not part of the kinematic chain: they get the range and velocity
bound here directly. The model's other joints (finger slides, objects' free
joints) are frozen, with the fingers held open, the conservative shape for
collision checks.
"""

from __future__ import annotations

import copy
import math

import daqp
import mink
import mujoco
import numpy as np
import qpsolvers

from stack.errors import UserError
from stack.executor.config import CollisionConfig, LimitsConfig
from stack.executor.robot import ARM, ARM_JOINTS, GRIPPERS, SIDES, JointLimits

_SLIDE_OR_HINGE = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))


class _BoxCollisionLimit(mink.CollisionAvoidanceLimit):
    """mink's collision limit for pairs against a box (the table), with an exact cull.

    mink culls by bounding spheres, which never culls a large flat box: every arm link
    would reach the narrow phase every step. A point's distance to a box is at least its
    largest excess over the box's half sizes along the box's axes, so a pair whose other
    geom's sphere is farther than the detection distance by that measure is skipped.
    The constraint rows are the same as mink's.
    """

    def __init__(self, model: mujoco.MjModel, *args, **kwargs) -> None:
        super().__init__(model, *args, **kwargs)
        pairs = np.array(self.geom_id_pairs, dtype=int).reshape(-1, 2)
        box = model.geom_type[pairs] == mujoco.mjtGeom.mjGEOM_BOX
        self._usable = bool(np.all(box.sum(axis=1) == 1))
        if self._usable:
            self.broadphase_min_pairs = 0  # always take the (box) broadphase below
            self._box = np.where(box[:, 0], pairs[:, 0], pairs[:, 1])
            self._other = np.where(box[:, 0], pairs[:, 1], pairs[:, 0])
            self._half = model.geom_size[self._box]
            self._reach = model.geom_rbound[self._other] + self.collision_detection_distance

    def _broadphase_survivors(self, data: mujoco.MjData) -> np.ndarray:
        if not self._usable:
            return super()._broadphase_survivors(data)
        rot = data.geom_xmat[self._box].reshape(-1, 3, 3)
        diff = data.geom_xpos[self._other] - data.geom_xpos[self._box]
        local = np.abs(np.einsum("nij,ni->nj", rot, diff))  # R^T diff: in the box's frame
        return np.flatnonzero((local - self._half).max(axis=1) <= self._reach)


def _find_one(names: list[str], suffixes: tuple[str, ...], what: str) -> int:
    hits = [i for i, n in enumerate(names) if n.endswith(suffixes)]
    if len(hits) != 1:
        found = "none" if not hits else ", ".join(names[i] for i in hits)
        raise UserError(f"the limits model needs exactly one {what} (found {found})")
    return hits[0]


def _subtree_geoms(model: mujoco.MjModel, root: int) -> list[int]:
    def under(b: int) -> bool:
        while b > 0:
            if b == root:
                return True
            b = model.body_parentid[b]
        return False

    return [g for g in range(model.ngeom) if under(model.geom_bodyid[g])]


class LimitsFilter:
    def __init__(
        self,
        model: mujoco.MjModel,
        desc: JointLimits,
        cfg: LimitsConfig,
        control_dt: float,
        mode: str = "joint",
    ) -> None:
        self.cfg = cfg
        self.dt = control_dt
        self.mode = mode
        self.model = m = copy.deepcopy(model)  # ranges and limits are edited below
        jnames = [m.joint(j).name for j in range(m.njnt)]
        arm_jnt = [
            _find_one(jnames, (f"{s}/{n}", f"{s}_{n}"), f"{s} {n} joint")
            for s in SIDES
            for n in ARM_JOINTS
        ]
        self.qadr = m.jnt_qposadr[arm_jnt].copy()
        self.vadr = m.jnt_dofadr[arm_jnt].copy()
        self._set_ranges(desc, arm_jnt)
        self.configuration = mink.Configuration(m, self.q)
        self.posture = mink.PostureTask(m, cost=cfg.posture_cost)
        self.limits: list = [
            mink.ConfigurationLimit(
                m, gain=cfg.range_gain, min_distance_from_limits=cfg.range_margin
            ),
            mink.VelocityLimit(
                m,
                {jnames[j]: desc.vmax[ARM][i] * cfg.velocity_scale for i, j in enumerate(arm_jnt)},
            ),
        ]
        self.collisions = _collision_limits(m, arm_jnt, cfg.collision)
        self.limits += [limit for limit, _ in self.collisions]
        frozen = sorted(set(range(m.nv)) - set(self.vadr.tolist()))
        self.constraints = [mink.DofFreezingTask(m, dof_indices=frozen)] if frozen else []
        self.frames: list[mink.FrameTask] = _frame_tasks(m, cfg) if mode == "ee" else []
        self.tasks: list = [*self.frames, self.posture]
        if mode == "ee":
            self.posture.set_cost(cfg.ee.posture_cost)
        self._target = self.q.copy()
        self._hessian = np.eye(len(self.vadr))
        self._grip = np.zeros(2)
        self.nearest = math.nan  # distance of the nearest collision pair in range (m), or NaN
        self.collision_active = False  # the collision limit cut this step
        self.fallback = False  # the QP had no solution: stepped toward the range instead

    def _set_ranges(self, desc: JointLimits, arm_jnt: list[int]) -> None:
        """The description's ranges are the robot's truth; the model's may differ. Joints
        that are not the arms' (the fingers) are left free, at their open end."""
        m, cfg, dt = self.model, self.cfg, self.dt
        lo, hi = np.asarray(desc.lo, float), np.asarray(desc.hi, float)
        self.grip_lo, self.grip_hi = lo[GRIPPERS], hi[GRIPPERS]
        self.grip_step = np.asarray(desc.vmax, float)[GRIPPERS] * cfg.velocity_scale * dt
        self.q = m.qpos0.copy()
        for j in range(m.njnt):
            if j in arm_jnt:
                continue
            if m.jnt_limited[j] and int(m.jnt_type[j]) in _SLIDE_OR_HINGE:
                r = m.jnt_range[j]
                self.q[m.jnt_qposadr[j]] = r[0] if abs(r[0]) > abs(r[1]) else r[1]  # open
            m.jnt_limited[j] = 0
        for i, j in enumerate(arm_jnt):
            m.jnt_range[j] = (lo[ARM][i], hi[ARM][i])
            m.jnt_limited[j] = 1
        self.lo_arm = lo[ARM] + cfg.range_margin
        self.hi_arm = hi[ARM] - cfg.range_margin
        if np.any(self.lo_arm >= self.hi_arm):
            raise UserError("limits.range_margin leaves no room inside a joint range: lower it")
        self.arm_step = np.asarray(desc.vmax, float)[ARM] * cfg.velocity_scale * dt

    def reset(self, q14: np.ndarray) -> None:
        self.q[self.qadr] = q14[ARM]
        self._grip[:] = np.clip(q14[GRIPPERS], self.grip_lo, self.grip_hi)
        self.configuration.update(self.q)

    def state(self) -> np.ndarray:
        out = np.empty(14)
        out[ARM] = self.q[self.qadr]
        out[GRIPPERS] = self._grip
        return out

    def step(self, target: np.ndarray, out: np.ndarray, joints: bool = False) -> np.ndarray:
        """Limit the blended `target` into `out`: 14 joints in joint mode (or with
        `joints`), else per arm [x y z rx ry rz gripper] (world frame, rotation vector)."""
        self.configuration.update(self.q)
        if self.mode == "ee" and not joints:
            dq = self._solve_frames(target)
        else:
            dq = self._solve_posture(target[ARM])
        q_arm = self.q[self.qadr]
        self.fallback = dq is None
        if dq is None:  # only reachable from outside the ranges: head back inside, bounded
            back = np.clip(q_arm, self.lo_arm, self.hi_arm) - q_arm
            dq = np.clip(back, -self.arm_step, self.arm_step)
        q_arm += dq
        self.q[self.qadr] = q_arm
        g = self._grip
        g += np.clip(
            np.clip(target[GRIPPERS], self.grip_lo, self.grip_hi) - g,
            -self.grip_step,
            self.grip_step,
        )
        out[ARM] = q_arm
        out[GRIPPERS] = g
        return out

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """mink's ConfigurationLimit and VelocityLimit on the arm joints, as box bounds on
        the step (their QP rows are +-identity rows; daqp takes them as simple bounds)."""
        q = self.q[self.qadr]
        lim = self.limits[0]
        upper = np.minimum(lim.gain * (lim.upper[self.qadr] - q), self.arm_step)
        lower = np.maximum(lim.gain * (lim.lower[self.qadr] - q), -self.arm_step)
        return lower, upper

    def _collision_rows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """mink's collision rows that are live (a pair inside the detection distance)."""
        self.nearest, self.collision_active = math.nan, False
        rows, bounds = [], []
        for limit, dmin in self.collisions:
            c = limit.compute_qp_inequalities(self.configuration, self.dt)
            live = np.isfinite(c.h)
            if live.any():
                h = c.h[live] * self.dt  # mink 1.3 states this bound per second; QP: per step
                self._near(h, dmin)
                rows.append(c.G[live][:, self.vadr])
                bounds.append(h)
        if not rows:
            return None
        return np.ascontiguousarray(np.vstack(rows)), np.concatenate(bounds)

    def _near(self, h: np.ndarray, dmin: float) -> None:
        """The nearest live pair's distance, read back from its bound gain (d - dmin)."""
        d = dmin + max(float(h.min()), 0.0) / self.cfg.collision.gain
        self.nearest = d if math.isnan(self.nearest) else min(self.nearest, d)

    def _solve_posture(self, target_arm: np.ndarray) -> np.ndarray | None:
        """The posture task's step, cut to the limits. Its Hessian is a multiple of the
        identity, so without a live collision row the QP's answer is the clipped step."""
        want = target_arm - self.q[self.qadr]
        lower, upper = self._bounds()
        if np.any(lower > upper + 1e-12):
            return None
        rows = self._collision_rows()
        if rows is None:
            return np.clip(want, lower, upper)
        G, h = rows
        w = self.cfg.posture_cost**2
        H = self._hessian * (w + self.cfg.damping)
        bupper = np.concatenate([upper, h])
        blower = np.concatenate([lower, np.full(len(h), -1e30)])
        x, _, flag, _ = daqp.solve(H, -w * want, G, bupper, blower, np.zeros(len(bupper), np.int32))
        if flag < 1:
            return None
        self.collision_active = bool(np.any(G @ x >= h - 1e-9))
        return x

    def _solve_frames(self, target: np.ndarray) -> np.ndarray | None:
        """ee mode: mink's frame tasks and limits through solve_ik's own QP build."""
        for k, task in enumerate(self.frames):
            a = target[7 * k : 7 * k + 6]
            task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.exp(a[3:6]), a[:3]))
        self._target[:] = self.q  # posture: stay put where the frames leave freedom
        self.posture.set_target(self._target)
        problem = mink.build_ik(
            self.configuration, self.tasks, self.dt, self.cfg.damping, self.limits, self.constraints
        )
        n = sum(limit.max_num_contacts for limit, _ in self.collisions)
        if n:  # the collision rows come last; per second in mink 1.3, per step in the QP
            problem.h[-n:] *= self.dt
        result = qpsolvers.solve_problem(problem, solver="daqp")
        if not result.found:
            return None
        dq = result.x[self.vadr]
        self.nearest, self.collision_active = math.nan, False
        start = len(problem.h) - n
        for limit, dmin in self.collisions:
            G = problem.G[start : start + limit.max_num_contacts]
            h = problem.h[start : start + limit.max_num_contacts]
            start += limit.max_num_contacts
            live = np.isfinite(h)
            if live.any():
                self._near(h[live], dmin)
                self.collision_active |= bool(np.any(G[live] @ result.x >= h[live] - 1e-9))
        return dq


def _collision_limits(m: mujoco.MjModel, arm_jnt: list[int],
                      col: CollisionConfig) -> list[tuple[mink.CollisionAvoidanceLimit, float]]:
    """One mink limit per kind of pair, with its minimum distance: the arms keep
    `min_distance` from each other, the table only `table_min_distance` (grasping on it
    needs the fingers close)."""
    if not (col.enabled and col.pairs):
        return []
    groups: dict[str, list[int]] = {}
    for k, s in enumerate(SIDES):  # an arm: every geom under the body above its waist
        waist_body = m.jnt_bodyid[arm_jnt[6 * k]]
        groups[f"{s}_arm"] = _subtree_geoms(m, m.body_parentid[waist_body])
    gnames = [m.geom(g).name for g in range(m.ngeom)]
    missing = [g for g in col.table_geoms if g not in gnames]
    if missing:
        raise UserError(
            f"table geom {missing[0]!r} is not in the limits model: set "
            "limits.collision.table_geoms to the table's geom names"
        )
    groups["table"] = [gnames.index(g) for g in col.table_geoms]
    out = []
    for table, dmin, det in (
        (False, col.min_distance, col.detection_distance),
        (True, col.table_min_distance, col.table_detection_distance),
    ):
        pairs = [(groups[a], groups[b]) for a, b in col.pairs if ("table" in (a, b)) == table]
        if not pairs:
            continue
        kind = _BoxCollisionLimit if table else mink.CollisionAvoidanceLimit
        limit = kind(m, pairs, gain=col.gain, minimum_distance_from_collisions=dmin,
                     collision_detection_distance=det)
        out.append((limit, dmin))
    return out


def _frame_tasks(m: mujoco.MjModel, cfg: LimitsConfig) -> list[mink.FrameTask]:
    """End-effector mode: one frame task per gripper body named in `ee.frames`."""
    bnames = [m.body(b).name for b in range(m.nbody)]
    tasks = []
    for suffix in cfg.ee.frames:
        b = _find_one(bnames, (suffix,), f"end-effector body ending in {suffix!r}")
        tasks.append(mink.FrameTask(bnames[b], "body", position_cost=cfg.ee.position_cost,
                                    orientation_cost=cfg.ee.orientation_cost))
    return tasks
