"""The 3D robot in the recording: the scene's geometry once (static), body poses per step.

Bodies are logged flat under /world/robot, each posed in the world frame, with its geoms
as static children. Poses come from the twin's ground truth (`bodies/xpos`, `bodies/xquat`)
when it matches the model, else from forward kinematics of the measured joints on our
own MjData (the real robot has no ground truth, but its joints are measured).
"""

from __future__ import annotations

import mujoco
import numpy as np
import rerun as rr

from robots.aloha.description import ARM_JOINTS, SIDES
from stack.recorder import entities as E
from stack.recorder.columns import ColumnBuffer

# gym-aloha's vx300s finger slide range (m), used when the model does not limit the joint.
FINGER_RANGE = (0.021, 0.057)
ROBOT_POSES = E.ROBOT  # the buffer key for the batch of all body poses of a step
PATH_COLORS = {"left": (66, 135, 245), "right": (245, 130, 48)}
_G = mujoco.mjtGeom
_DRAWN = {int(_G.mjGEOM_MESH), int(_G.mjGEOM_BOX), int(_G.mjGEOM_SPHERE), int(_G.mjGEOM_CYLINDER),
          int(_G.mjGEOM_CAPSULE)}


class Robot3D:
    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.names = [model.body(i).name or f"body{i}" for i in range(model.nbody)]
        shown = {int(model.geom_bodyid[g]) for g in range(model.ngeom) if _shown(model, g)}
        # Only bodies with visible geometry are posed (a flexcomp cloth adds a body per vertex).
        self.moving = [b for b in sorted(shown) if b > 0 and _moves(model, b)]
        self.fixed = [b for b in sorted(shown) if b > 0 and not _moves(model, b)]
        self.qadr, self.fingers = _joint_map(model)
        self.grippers = {s: _find_body(model, s, "gripper_link") for s in SIDES}

    # --- once -----------------------------------------------------------------------------
    def log_static(self, stream: rr.RecordingStream) -> None:
        m = self.model
        mujoco.mj_kinematics(m, self.data)
        stream.log(E.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for b in self.fixed:  # bodies that never move: their pose once
            stream.log(E.body(self.names[b]), _transform(self.data, b), static=True)
        for g in range(m.ngeom):
            shape = _geom_shape(m, g)
            if shape is None:
                continue
            path = f"{E.body(self.names[m.geom_bodyid[g]])}/geom{g}"
            quat = m.geom_quat[g]
            stream.log(
                path,
                rr.Transform3D(
                    translation=m.geom_pos[g], quaternion=[quat[1], quat[2], quat[3], quat[0]]
                ),
                shape,
                static=True,
            )

    # --- per step -------------------------------------------------------------------------
    def add_step(
        self, buf: ColumnBuffer, step: int, t: float, q14: np.ndarray, gt: dict
    ) -> None:
        xpos, xquat = gt.get("bodies/xpos"), gt.get("bodies/xquat")
        if xpos is None or xquat is None or len(xpos) != self.model.nbody:
            if not self.qadr:
                return  # no ground truth and no joint map: the robot stays at its static pose
            self._forward(q14)
            xpos, xquat = self.data.xpos, self.data.xquat
        idx = self.moving
        pos = np.asarray(xpos, np.float32)[idx]
        quat = np.asarray(xquat, np.float32)[idx][:, [1, 2, 3, 0]]  # wxyz -> xyzw
        buf.add(ROBOT_POSES, "poses", step, t, (pos, quat))

    def send_poses(self, stream: rr.RecordingStream, indexes: list, rows: list) -> None:
        """Each moving body's poses over a batch of steps: one column per body."""
        pos = np.stack([r[0] for r in rows], axis=1)  # [body, step, 3]
        quat = np.stack([r[1] for r in rows], axis=1)
        for k, b in enumerate(self.moving):
            stream.send_columns(
                E.body(self.names[b]),
                indexes=indexes,
                columns=rr.Transform3D.columns(translation=pos[k], quaternion=quat[k]),
            )

    def chunk_paths(self, actions: np.ndarray) -> rr.LineStrips3D | None:
        """The gripper paths a chunk proposes, by forward kinematics of each of its rows."""
        sides = [s for s in SIDES if self.grippers[s] is not None]
        if not self.qadr or not sides:
            return None
        paths: dict[str, list[np.ndarray]] = {s: [] for s in sides}
        for row in actions:
            self._forward(row)
            for s in sides:
                paths[s].append(self.data.xpos[self.grippers[s]].copy())
        return rr.LineStrips3D(
            [np.array(paths[s]) for s in sides],
            colors=[PATH_COLORS[s] for s in sides],
            radii=0.003,
            labels=[f"{s} gripper (chunk)" for s in sides],
        )

    def _forward(self, q14: np.ndarray) -> None:
        d = self.data
        for i, adr in self.qadr.items():
            d.qpos[adr] = q14[i]
        for i, adrs in self.fingers.items():
            g = float(np.clip(q14[i], 0.0, 1.0))
            for adr, (lo, hi, sign) in adrs:
                d.qpos[adr] = sign * (lo + g * (hi - lo))
        mujoco.mj_kinematics(self.model, d)


def _transform(d: mujoco.MjData, b: int) -> rr.Transform3D:
    q = d.xquat[b]
    return rr.Transform3D(translation=d.xpos[b], quaternion=[q[1], q[2], q[3], q[0]])


def _moves(m: mujoco.MjModel, b: int) -> bool:
    """True when the body or one of its ancestors has a joint (or is a mocap body)."""
    while b > 0:
        if m.body_jntnum[b] > 0 or m.body_mocapid[b] >= 0:
            return True
        b = m.body_parentid[b]
    return False


def _joint_map(m: mujoco.MjModel) -> tuple[dict[int, int], dict[int, list]]:
    """Joint-vector index -> qpos address for the arm joints, and the gripper fingers.

    Names are matched as `<prefix with side>/<joint>`, as in gym-aloha's vx300s
    (`vx300s_left/waist`). A gripper value g in [0, 1] opens the left finger to
    lo + g (hi - lo) and the right finger to the mirror (gym-aloha: right = -left).
    """
    arms: dict[int, int] = {}
    fingers: dict[int, list] = {}
    for j in range(m.njnt):
        prefix, _, name = m.joint(j).name.rpartition("/")
        for k, side in enumerate(SIDES):
            if side not in prefix:
                continue
            base = 7 * k
            if name in ARM_JOINTS:
                arms[base + ARM_JOINTS.index(name)] = int(m.jnt_qposadr[j])
            elif name in ("left_finger", "right_finger"):
                sign = 1.0 if name == "left_finger" else -1.0
                lo, hi = FINGER_RANGE
                if m.jnt_limited[j]:  # the right finger's range is the left's, mirrored
                    lo, hi = sorted(sign * float(x) for x in m.jnt_range[j])
                fingers.setdefault(base + 6, []).append((int(m.jnt_qposadr[j]), (lo, hi, sign)))
    if len(arms) != 12:
        return {}, {}
    return arms, fingers


def _find_body(m: mujoco.MjModel, side: str, name: str) -> int | None:
    for b in range(m.nbody):
        prefix, _, base = m.body(b).name.rpartition("/")
        if base == name and side in prefix:
            return b
    return None


def _shown(m: mujoco.MjModel, g: int) -> bool:
    """Visible geoms (groups 0-2, MuJoCo's default) of a kind we draw."""
    return m.geom_group[g] < 3 and m.geom_rgba[g][3] > 0 and int(m.geom_type[g]) in _DRAWN


def _geom_shape(m: mujoco.MjModel, g: int):
    """The geom as a Rerun shape in its own frame, or None for what a reviewer need not see."""
    if not _shown(m, g):
        return None
    rgba = _geom_rgba(m, g)
    t, size = int(m.geom_type[g]), m.geom_size[g]
    if t == int(_G.mjGEOM_MESH):
        mid = m.geom_dataid[g]
        v0, nv = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
        f0, nf = m.mesh_faceadr[mid], m.mesh_facenum[mid]
        verts = m.mesh_vert[v0 : v0 + nv]
        faces = m.mesh_face[f0 : f0 + nf]
        return rr.Mesh3D(
            vertex_positions=verts,
            triangle_indices=faces,
            vertex_normals=_vertex_normals(verts, faces),
            albedo_factor=rgba,
        )
    if t == int(_G.mjGEOM_BOX):
        return rr.Boxes3D(half_sizes=[size], colors=[rgba], fill_mode="solid")
    if t == int(_G.mjGEOM_SPHERE):
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[rgba], fill_mode="solid")
    if t == int(_G.mjGEOM_CYLINDER):
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[rgba])
    if t == int(_G.mjGEOM_CAPSULE):
        return rr.Capsules3D(
            lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[rgba]
        )
    return None


def _geom_rgba(m: mujoco.MjModel, g: int) -> np.ndarray:
    mat = m.geom_matid[g]
    rgba = m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g]
    return (np.clip(rgba, 0, 1) * 255).astype(np.uint8)


def _vertex_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals, so the meshes shade smoothly in the viewer."""
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    vn = np.zeros_like(verts)
    for k in range(3):
        np.add.at(vn, faces[:, k], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.maximum(norm, 1e-12)
