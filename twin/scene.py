"""The bimanual ALOHA scene, built with MjSpec from the ViperX vx300s MJCF that gym-aloha ships.

The arm models and meshes are read from the installed `gym_aloha` package (never copied
here). What this module changes, and why:
- the gym-aloha demo cube, its keyframe and its demo cameras are removed; the three ALOHA
  cameras are added (`cam_high` over the workspace, a wrist camera on each gripper link);
- the table mesh (an 8-vertex slab) becomes a box of the same extent: box contacts are
  cheaper and better behaved than mesh contacts;
- lights never cast shadows and MSAA is off (DESIGN.md section 13: 7x faster rendering);
- physics: Newton solver, elliptic friction cones (friction grasps slip less), dt 2 ms by
  default (the stack's twin runs at 4 ms: configs/robots/aloha_twin.yaml);
- the two finger slides of each gripper stay two actuators, always driven from one value
  (the finger opening in metres; right_finger = -left_finger), see `GRIPPER_ACTUATORS`.

Tasks add their objects through a hook that receives the spec before compilation.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path

import mujoco
import numpy as np

ARM_PREFIXES = ("vx300s_left", "vx300s_right")
ARM_JOINT_SUFFIXES = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")

# The 14-vector of DESIGN.md section 4, in its order, with the twin's unit per entry.
JOINT_NAMES: tuple[str, ...] = tuple(
    f"{side}_{j}" for side in ("left", "right") for j in (*ARM_JOINT_SUFFIXES, "gripper")
)
GRIPPER_INDICES = (6, 13)
ARM_INDICES = tuple(i for i in range(14) if i not in GRIPPER_INDICES)

# Finger opening in metres (the left_finger slide; right_finger mirrors it).
GRIPPER_OPEN = 0.057
GRIPPER_CLOSED = 0.021

# The gym-aloha home pose (its keyframe), grippers open.
HOME_Q14 = np.array(
    [0.0, -0.96, 1.16, 0.0, -0.3, 0.0, GRIPPER_OPEN] * 2,
    dtype=np.float64,
)

# Tool centre point on the gripper link's x axis (the pointing direction), metres.
TCP_OFFSET = 0.135
TCP_SITES = tuple(f"{p}/tcp" for p in ARM_PREFIXES)
FINGER_GEOMS = tuple(
    (f"{p}/10_left_gripper_finger", f"{p}/10_right_gripper_finger") for p in ARM_PREFIXES
)


def finger_gap(opening: float) -> float:
    """Distance between the finger pads (m) at a gripper opening (the left_finger slide)."""
    return 2.0 * opening - 0.0448


# The same names as robots/aloha/description.py (twin/ cannot import robots/):
# tests/robots/test_description.py keeps them equal.
CAMERAS = ("cam_high", "cam_left_wrist", "cam_right_wrist")

TABLE_HALF = (0.6096, 0.381, 0.015)  # the gym-aloha tabletop slab, metres
TABLE_CENTER = (0.0, 0.6, -0.015)  # its top face is z = 0

TaskHook = Callable[[mujoco.MjSpec], None]


def assets_dir() -> Path:
    """The installed gym-aloha asset folder (vx300s MJCF + meshes)."""
    import gym_aloha  # imported here: only its data files are used

    path = Path(gym_aloha.__file__).resolve().parent / "assets"
    if not (path / "vx300s_left.xml").is_file():
        raise FileNotFoundError(
            f"gym-aloha assets not found under {path}: reinstall gym-aloha==0.1.3"
        )
    return path


def mjcf_joint(name: str) -> tuple[str, ...]:
    """MJCF joint names behind one joint-vector name (`left_gripper` -> both finger slides)."""
    side, _, joint = name.partition("_")
    prefix = f"vx300s_{side}"
    if joint == "gripper":
        return (f"{prefix}/left_finger", f"{prefix}/right_finger")
    return (f"{prefix}/{joint}",)


def _resolve_range_key(key: str) -> str:
    """Accept `left_waist` or the MJCF's `vx300s_left/waist`; return the joint-vector name."""
    if key in JOINT_NAMES:
        return key
    for name in JOINT_NAMES:
        if key in mjcf_joint(name):
            return name
    raise ValueError(f"unknown joint {key!r} in joint_ranges: use one of {', '.join(JOINT_NAMES)}")


def _look_at_xyaxes(pos, target, up=(0.0, 0.0, 1.0)) -> list[float]:
    """Camera x/y axes so that it looks from `pos` at `target` (MuJoCo cameras look along -z)."""
    fwd = np.asarray(target, float) - np.asarray(pos, float)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, np.asarray(up, float))
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, fwd)
    return [*right, *cam_up]


def _strip_demo_content(spec: mujoco.MjSpec) -> None:
    for name in ("box", "table", "midair"):
        body = spec.body(name)
        if body is not None:
            spec.delete(body)
    for cam in list(spec.cameras):
        spec.delete(cam)
    for light in list(spec.lights):
        spec.delete(light)
    for key in list(spec.keys):
        spec.delete(key)


def _add_environment(spec: mujoco.MjSpec) -> None:
    wb = spec.worldbody
    table = wb.add_body(name="table", pos=list(TABLE_CENTER))
    table.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(TABLE_HALF),
        rgba=[0.2, 0.2, 0.22, 1.0],
        friction=[1.0, 0.005, 0.0001],
    )
    # A floor under the table, for depth realism only (no contacts).
    wb.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3.0, 3.0, 0.1],
        pos=[0.0, 0.6, -0.75],
        rgba=[0.45, 0.45, 0.42, 1.0],
        contype=0,
        conaffinity=0,
    )
    # Two directional lights, no shadows (7x faster rendering, DESIGN.md section 13).
    for pos, direction in (
        ((-0.6, -0.2, 1.5), (0.4, 0.6, -1.0)),
        ((0.6, 1.2, 1.5), (-0.4, -0.5, -1.0)),
    ):
        light = wb.add_light(pos=list(pos), dir=list(direction), castshadow=False)
        light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        light.diffuse = [0.45, 0.45, 0.45]
        light.specular = [0.2, 0.2, 0.2]


def _add_cameras(spec: mujoco.MjSpec) -> None:
    # cam_high: the ALOHA head camera, on the top frame behind the workspace, looking down.
    pos, target = (0.0, 0.15, 0.62), (0.0, 0.55, 0.0)
    spec.worldbody.add_camera(
        name="cam_high", pos=list(pos), xyaxes=_look_at_xyaxes(pos, target), fovy=58.0
    )
    # Wrist cameras: on top of each gripper link (it turns with wrist_rotate), looking forward
    # and down at the fingers, wide field of view as the ALOHA's wrist cameras.
    tilt = math.radians(50.0)
    for side, prefix in (("left", ARM_PREFIXES[0]), ("right", ARM_PREFIXES[1])):
        link = spec.body(f"{prefix}/gripper_link")
        link.add_camera(
            name=f"cam_{side}_wrist",
            pos=[0.05, 0.0, 0.06],
            xyaxes=[0.0, -1.0, 0.0, math.sin(tilt), 0.0, math.cos(tilt)],
            fovy=70.0,
        )


def _add_tcp_sites(spec: mujoco.MjSpec) -> None:
    # The tool centre point: between the finger pads, 1.9 cm above the finger tips.
    for prefix in ARM_PREFIXES:
        spec.body(f"{prefix}/gripper_link").add_site(
            name=f"{prefix}/tcp",
            pos=[TCP_OFFSET, 0.0, 0.0],
            size=[0.004, 0.0, 0.0],
            rgba=[1.0, 0.0, 0.0, 0.0],
        )


def _configure_physics_and_visual(spec: mujoco.MjSpec, physics_dt: float, sleep: bool) -> None:
    spec.option.timestep = physics_dt
    if sleep:
        # MuJoCo's sleeping islands: a tree still (every dof under sleep_tolerance, 1 mm/s)
        # for 10 steps leaves the pipeline with its contacts until something awake touches
        # it; the arms (actuated) never sleep. The resting cloth is most of a fold's cost.
        spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = 50
    spec.option.ls_iterations = 20
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.quality.offsamples = 0
    spec.visual.quality.shadowsize = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    # Fixed visual extent so near/far planes are known in metres: 1 cm to 5 m.
    spec.stat.extent = 1.0
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 5.0
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960


def _apply_joint_ranges(spec: mujoco.MjSpec, joint_ranges: Mapping[str, tuple[float, float]]):
    for key, rng in joint_ranges.items():
        name = _resolve_range_key(key)
        lo, hi = (float(v) for v in rng)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(
                f"joint_ranges[{key!r}] = {rng!r}: give a finite (lo, hi) with lo < hi"
            )
        for j, mjcf_name in enumerate(mjcf_joint(name)):
            # right_finger mirrors left_finger: its range is the negated opening range.
            jlo, jhi = (lo, hi) if j == 0 else (-hi, -lo)
            spec.joint(mjcf_name).range = [jlo, jhi]
            for act in spec.actuators:
                if act.target == mjcf_name:
                    act.ctrlrange = [jlo, jhi]


def build_spec(
    task_hook: TaskHook | None = None,
    physics_dt: float = 0.002,
    joint_ranges: Mapping[str, tuple[float, float]] | None = None,
    sleep: bool = False,
) -> mujoco.MjSpec:
    """The scene as an MjSpec: arms, table, lights, cameras, physics; `task_hook(spec)` adds
    the task's objects; `sleep` lets still objects sleep. Compile it with `spec.compile()`."""
    if not (physics_dt > 0 and math.isfinite(physics_dt)):
        raise ValueError(f"physics_dt = {physics_dt!r}: give a positive time step in seconds")
    spec = mujoco.MjSpec.from_file(str(assets_dir() / "bimanual_viperx_transfer_cube.xml"))
    spec.modelname = "aloha_twin"
    _strip_demo_content(spec)
    _add_environment(spec)
    _add_cameras(spec)
    _add_tcp_sites(spec)
    _configure_physics_and_visual(spec, physics_dt, sleep)
    if joint_ranges:
        _apply_joint_ranges(spec, joint_ranges)
    if task_hook is not None:
        task_hook(spec)
    return spec


def arms_spec(
    physics_dt: float = 0.002, joint_ranges: Mapping[str, tuple[float, float]] | None = None
) -> mujoco.MjSpec:
    """Arms + table + cameras, no task objects: for IK and collision models elsewhere."""
    return build_spec(None, physics_dt, joint_ranges)


def arms_model(
    physics_dt: float = 0.002, joint_ranges: Mapping[str, tuple[float, float]] | None = None
) -> mujoco.MjModel:
    """The compiled arms-only model (same joint and actuator layout as every task's world)."""
    return arms_spec(physics_dt, joint_ranges).compile()


def arms_model_xml(joint_ranges: Mapping[str, tuple[float, float]] | None = None) -> str:
    """The arms-only scene as a self-contained MJCF string (mesh paths absolute)."""
    spec = arms_spec(joint_ranges=joint_ranges)
    spec.meshdir = str(assets_dir())
    spec.compile()
    return spec.to_xml()


class JointMap:
    """Index maps between the 14-vector and a compiled model's qpos/qvel/ctrl."""

    def __init__(self, model: mujoco.MjModel):
        qadr, dadr, act = [], [], []
        for name in JOINT_NAMES:
            mj = mjcf_joint(name)
            jid = model.joint(mj[0]).id
            qadr.append(model.jnt_qposadr[jid])
            dadr.append(model.jnt_dofadr[jid])
            act.append(_actuator_for(model, jid))
        self.qpos = np.array(qadr, dtype=np.intp)
        self.qvel = np.array(dadr, dtype=np.intp)
        self.ctrl = np.array(act, dtype=np.intp)
        # The mirrored finger slide of each gripper, driven with the negated opening.
        mirror_q, mirror_act = [], []
        for gi in GRIPPER_INDICES:
            jid = model.joint(mjcf_joint(JOINT_NAMES[gi])[1]).id
            mirror_q.append(model.jnt_qposadr[jid])
            mirror_act.append(_actuator_for(model, jid))
        self.mirror_qpos = np.array(mirror_q, dtype=np.intp)
        self.mirror_ctrl = np.array(mirror_act, dtype=np.intp)
        self.ctrl_lo = model.actuator_ctrlrange[self.ctrl, 0].copy()
        self.ctrl_hi = model.actuator_ctrlrange[self.ctrl, 1].copy()
        self.joint_lo = np.array(
            [model.jnt_range[model.joint(mjcf_joint(n)[0]).id, 0] for n in JOINT_NAMES]
        )
        self.joint_hi = np.array(
            [model.jnt_range[model.joint(mjcf_joint(n)[0]).id, 1] for n in JOINT_NAMES]
        )

    def set_q14(self, model: mujoco.MjModel, data: mujoco.MjData, q14: np.ndarray) -> None:
        """Write a 14-vector into qpos (fingers mirrored), zero those velocities."""
        data.qpos[self.qpos] = q14
        data.qpos[self.mirror_qpos] = -q14[list(GRIPPER_INDICES)]
        data.qvel[self.qvel] = 0.0


def _actuator_for(model: mujoco.MjModel, joint_id: int) -> int:
    for a in range(model.nu):
        if (
            model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == joint_id
        ):
            return a
    raise ValueError(f"no actuator drives joint {model.joint(joint_id).name!r}")
