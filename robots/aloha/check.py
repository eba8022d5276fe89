"""URDF vs MJCF: do the robot description and the twin's model describe the same ALOHA?

Compared, joint by joint and frame by frame:
- joint order: the MJCF's qpos and actuator order against the stack's joint vector;
- joint axes and anchors, in the world frame at the zero configuration;
- joint ranges, and the ctrlrange of the position actuator that drives each joint (a target
  outside it is clipped by MuJoCo); ranges that are each other's negation are called mirrored;
- velocity limits: MJCF has none (position actuators), so they are noted, not compared;
- gripper coupling: the URDF's mimic (the second finger = -1 x the first) against the MJCF;
- link frame positions and orientations at seeded random configurations inside the common
  range, FK by yourdfpy against MuJoCo's mj_kinematics at the same joint values.

Every difference above its tolerance is a `Mismatch` with its size; smaller ones are listed
among the notes with their largest size, so nothing is hidden and nothing is noise.
"""

from __future__ import annotations

import importlib.util
import os

# MuJoCo picks its GL backend when first imported: keep the twin's headless one (EGL) even
# when this module is the first to import mujoco in a process that renders later.
os.environ.setdefault("MUJOCO_GL", "egl")

from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import yourdfpy  # noqa: E402

from robots.aloha import description as desc_mod  # noqa: E402
from robots.aloha.check_report import (  # noqa: E402
    DEFAULT_TOLERANCES,
    CheckReport,
    Mismatch,
    Tolerances,
    round_list,
)

__all__ = ["CheckReport", "Mismatch", "Tolerances", "gym_aloha_mjcf", "run_check"]

# Links whose frames both models have (URDF "<side>/<link>", gym-aloha "vx300s_<side>/<link>").
COMPARED_LINKS = (
    "shoulder_link",
    "upper_arm_link",
    "upper_forearm_link",
    "lower_forearm_link",
    "wrist_link",
    "gripper_link",
    "left_finger_link",
    "right_finger_link",
)


@dataclass
class _Model:
    """The MJCF side: a compiled model and where each stack joint lives in it."""

    model: mujoco.MjModel
    label: str
    joints: dict[str, int]  # stack joint name (and "<side>_gripper_mirror") -> MJCF joint id
    bodies: dict[str, int]  # URDF link name -> MJCF body id


def gym_aloha_mjcf() -> Path:
    """The raw bimanual vx300s MJCF that gym-aloha ships (its transfer-cube scene)."""
    spec = importlib.util.find_spec("gym_aloha")
    if spec is None or not spec.submodule_search_locations:
        raise ValueError("gym-aloha is not installed: pip install gym-aloha==0.1.3")
    path = Path(next(iter(spec.submodule_search_locations))) / "assets"
    return path / "bimanual_viperx_transfer_cube.xml"


def run_check(
    mjcf: str | Path | mujoco.MjModel | None = "twin",
    urdf: str | Path | None = None,
    samples: int = 20,
    seed: int = 0,
    tol: Tolerances = DEFAULT_TOLERANCES,
) -> CheckReport:
    """Compare a URDF (default: the description's) with an MJCF: "twin" (default) is the
    twin's arms as the stack builds them (with the description's ranges), None gym-aloha's
    raw vx300s scene, or give a path or a compiled model. Joints are found by name suffix:
    `<side>/<joint>` for arm joints, `<side>/left_finger` and `<side>/right_finger` for
    the gripper (gym-aloha and the twin name them `vx300s_<side>/...`)."""
    if samples < 1:
        raise ValueError(f"samples = {samples}: compare at least one configuration")
    urdf_path = Path(urdf) if urdf is not None else desc_mod.load_description().urdf_path
    if not urdf_path.exists():
        raise ValueError(f"URDF {urdf_path} does not exist: give the path of a URDF file")
    robot = yourdfpy.URDF.load(str(urdf_path), load_meshes=False, build_scene_graph=True)
    m = _load_mjcf(mjcf)
    rep = CheckReport(str(urdf_path), m.label, samples, seed, tol)
    if not _check_joints_present(robot, m, rep):
        return rep
    _check_order(m, rep)
    _check_axes(robot, m, rep, tol)
    _check_ranges(robot, m, rep, tol)
    _check_gripper_coupling(robot, m, rep)
    rep.notes.append(
        "velocity limits: the MJCF has none (position actuators); the URDF's "
        + _velocity_summary(robot)
        + " are enforced by the stack's executor, not by the twin"
    )
    _check_frames(robot, m, rep, tol, samples, seed)
    return rep


# ---- the MJCF side --------------------------------------------------------------------------


def _load_mjcf(mjcf: str | Path | mujoco.MjModel | None) -> _Model:
    if isinstance(mjcf, str) and mjcf == "twin":
        from robots.aloha.twin_backend import kinematics_model

        model, label = (
            kinematics_model(),
            "the twin as built (twin.arms_model with the description's ranges)",
        )
    elif isinstance(mjcf, mujoco.MjModel):
        model, label = (
            mjcf,
            f"compiled model '{mujoco.mj_id2name(mjcf, mujoco.mjtObj.mjOBJ_MODEL, 0) or '?'}'",
        )
    else:
        path = Path(mjcf) if mjcf is not None else gym_aloha_mjcf()
        if not path.exists():
            raise ValueError(f"MJCF {path} does not exist: give the path of an MJCF file")
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as e:
            raise ValueError(f"MJCF {path} does not load: {str(e).splitlines()[0]}") from None
        label = str(path)
    names = {model.joint(i).name: i for i in range(model.njnt)}
    joints: dict[str, int] = {}
    for stack_name in desc_mod.JOINT_NAMES:
        side, _, joint = stack_name.partition("_")
        if joint == "gripper":
            for suffix, key in (
                ("left_finger", stack_name),
                ("right_finger", f"{stack_name}_mirror"),
            ):
                jid = _by_suffix(names, f"{side}/{suffix}")
                if jid is not None:
                    joints[key] = jid
        else:
            jid = _by_suffix(names, f"{side}/{joint}")
            if jid is not None:
                joints[stack_name] = jid
    bodies = {}
    body_names = {model.body(i).name: i for i in range(model.nbody)}
    for side in desc_mod.SIDES:
        for link in COMPARED_LINKS:
            bid = _by_suffix(body_names, f"{side}/{link}")
            if bid is not None:
                bodies[f"{side}/{link}"] = bid
    return _Model(model, label, joints, bodies)


def _by_suffix(names: dict[str, int], suffix: str) -> int | None:
    """The one name `<...side>/<leaf>` for suffix `side/leaf` (e.g. vx300s_left/waist)."""
    side, leaf = suffix.split("/")
    hits = [
        i
        for n, i in names.items()
        if "/" in n and n.rsplit("/", 1)[1] == leaf and n.rsplit("/", 1)[0].endswith(side)
    ]
    return hits[0] if len(hits) == 1 else None


def _actuator(model: mujoco.MjModel, jid: int) -> int | None:
    for a in range(model.nu):
        if (
            model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == jid
        ):
            return a
    return None


def _urdf_joints(robot: yourdfpy.URDF) -> list[str]:
    """The stack joints plus each gripper's mirrored finger, as named in the URDF."""
    out = list(desc_mod.JOINT_NAMES)
    out += [
        f"{s}_gripper_mirror" for s in desc_mod.SIDES if f"{s}_gripper_mirror" in robot.joint_map
    ]
    return out


def _common_joints(robot: yourdfpy.URDF, m: _Model) -> list[str]:
    return [n for n in _urdf_joints(robot) if n in m.joints]


# ---- the checks -------------------------------------------------------------------------------


def _check_joints_present(robot: yourdfpy.URDF, m: _Model, rep: CheckReport) -> bool:
    ok = True
    for name in _urdf_joints(robot):
        in_urdf, in_mjcf = name in robot.joint_map, name in m.joints
        if in_urdf and in_mjcf:
            continue
        ok = ok and in_urdf
        rep.mismatches.append(
            Mismatch(
                "missing joint",
                name,
                "present" if in_urdf else "absent",
                "present" if in_mjcf else "absent",
                1.0,
                "joint",
            )
        )
    return ok and all(n in m.joints for n in desc_mod.JOINT_NAMES)


def _check_order(m: _Model, rep: CheckReport) -> None:
    names = desc_mod.JOINT_NAMES
    qadr = [int(m.model.jnt_qposadr[m.joints[n]]) for n in names]
    if qadr != sorted(qadr):
        got = [names[i] for i in np.argsort(qadr)]
        rep.mismatches.append(
            Mismatch(
                "joint order",
                "qpos",
                list(names),
                got,
                float(_displaced(qadr)),
                "joints",
                "the MJCF's qpos lists the joints in another order",
            )
        )
    acts = [_actuator(m.model, m.joints[n]) for n in names]
    for n, a in zip(names, acts, strict=True):
        if a is None:
            rep.mismatches.append(Mismatch("actuator", n, "driven", "no actuator", 1.0, "joint"))
    known = [a for a in acts if a is not None]
    if known != sorted(known):
        rep.mismatches.append(
            Mismatch(
                "joint order",
                "actuators",
                list(names),
                [names[acts.index(a)] for a in sorted(known)],
                float(_displaced(known)),
                "joints",
                "the MJCF's actuators come in another order",
            )
        )
    else:
        rep.notes.append(
            "joint order: qpos and actuators follow the stack's joint vector "
            "(each gripper's second finger slide follows its first)"
        )


def _displaced(seq: list[int]) -> int:
    return sum(1 for a, b in zip(seq, sorted(seq), strict=True) if a != b)


def _check_axes(robot: yourdfpy.URDF, m: _Model, rep: CheckReport, tol: Tolerances) -> None:
    model, data = m.model, mujoco.MjData(m.model)
    data.qpos[:] = 0.0  # the zero configuration in both models (finger slides at 0)
    mujoco.mj_kinematics(model, data)
    robot.update_cfg(np.zeros(robot.num_actuated_joints))
    worst_axis, worst_anchor = 0.0, 0.0
    for name in _common_joints(robot, m):
        j = robot.joint_map[name]
        T = np.array(robot.get_transform(j.child, desc_mod.ROOT_LINK))  # the joint frame
        ax_u = T[:3, :3] @ (np.asarray(j.axis, float) / np.linalg.norm(j.axis))
        anchor_u = T[:3, 3]
        jid = m.joints[name]
        ax_m, anchor_m = data.xaxis[jid].copy(), data.xanchor[jid].copy()
        ang = float(np.arccos(np.clip(ax_u @ ax_m, -1.0, 1.0)))
        dist = float(np.linalg.norm(anchor_u - anchor_m))
        if ang > tol.angle:
            rep.mismatches.append(
                Mismatch(
                    "axis",
                    name,
                    round_list(ax_u),
                    round_list(ax_m),
                    ang,
                    "rad",
                    "reversed: positive motion turns the other way" if ang > 3.0 else "",
                )
            )
        else:
            worst_axis = max(worst_axis, ang)
        if dist > tol.length:
            rep.mismatches.append(
                Mismatch("anchor", name, round_list(anchor_u), round_list(anchor_m), dist, "m")
            )
        else:
            worst_anchor = max(worst_anchor, dist)
    rep.notes.append(
        f"axes and anchors at the zero configuration: largest difference within tolerance "
        f"{worst_axis:.2g} rad, {worst_anchor:.2g} m"
    )


def _check_ranges(robot: yourdfpy.URDF, m: _Model, rep: CheckReport, tol: Tolerances) -> None:
    worst = 0.0
    for name in _common_joints(robot, m):
        j = robot.joint_map[name]
        jid = m.joints[name]
        unit, t = ("m", tol.length) if j.type == "prismatic" else ("rad", tol.angle)
        r_u = np.array([j.limit.lower, j.limit.upper], dtype=np.float64)
        if not m.model.jnt_limited[jid]:
            rep.mismatches.append(
                Mismatch("range", name, round_list(r_u), "unlimited", float("inf"), unit)
            )
            continue
        r_m = m.model.jnt_range[jid].astype(np.float64)
        size = float(np.max(np.abs(r_u - r_m)))
        if size > t:
            rep.mismatches.append(
                Mismatch(
                    "range", name, round_list(r_u), round_list(r_m), size, unit, _how(r_u, r_m, t)
                )
            )
        else:
            worst = max(worst, size)
        a = _actuator(m.model, jid)
        if a is None:
            continue
        c_m = m.model.actuator_ctrlrange[a].astype(np.float64)
        if not m.model.actuator_ctrllimited[a]:
            rep.mismatches.append(
                Mismatch(
                    "actuator ctrlrange", name, round_list(r_u), "unlimited", float("inf"), unit
                )
            )
            continue
        size = float(np.max(np.abs(r_u - c_m)))
        if size > t:
            rep.mismatches.append(
                Mismatch(
                    "actuator ctrlrange",
                    name,
                    round_list(r_u),
                    round_list(c_m),
                    size,
                    unit,
                    _how(r_u, c_m, t),
                )
            )
        else:
            worst = max(worst, size)
    rep.notes.append(
        "ranges and actuator ctrlranges: largest difference within tolerance "
        f"{worst:.2g} (rad or m)"
    )


def _how(r_u: np.ndarray, r_m: np.ndarray, t: float) -> str:
    """Which ends differ; a range that matches the other's negation is called mirrored."""
    flipped = -r_m[::-1]
    if np.all(np.abs(r_u - flipped) <= t):
        return "mirrored: the same range with the joint's sign flipped"
    direct = "; ".join(
        f"{end} limit differs by {r_m[i] - r_u[i]:+.4g}"
        for i, end in enumerate(("lower", "upper"))
        if abs(r_u[i] - r_m[i]) > t
    )
    if np.max(np.abs(r_u - flipped)) < np.max(np.abs(r_u - r_m)):
        off = "; ".join(
            f"{end} by {flipped[i] - r_u[i]:+.4g}"
            for i, end in enumerate(("lower", "upper"))
            if abs(r_u[i] - flipped[i]) > t
        )
        return f"nearly mirrored: with the sign flipped, the {off}"
    return direct


def _check_gripper_coupling(robot: yourdfpy.URDF, m: _Model, rep: CheckReport) -> None:
    model = m.model
    for side in desc_mod.SIDES:
        mirror = robot.joint_map.get(f"{side}_gripper_mirror")
        if mirror is None or mirror.mimic is None:
            continue
        if f"{side}_gripper_mirror" not in m.joints:
            continue  # reported as a missing joint
        a, b = m.joints[f"{side}_gripper"], m.joints[f"{side}_gripper_mirror"]
        coupled = None
        for e in range(model.neq):
            if model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT and {
                model.eq_obj1id[e],
                model.eq_obj2id[e],
            } == {a, b}:
                coupled = model.eq_data[e, :5].copy()
        if coupled is None:
            rep.notes.append(
                f"gripper coupling ({side}): the URDF mimics the second finger "
                f"(multiplier {mirror.mimic.multiplier:g}); the MJCF has no equality for it, so "
                "its two finger slides are coupled only by being driven with opposite targets"
            )
        elif abs(coupled[1] - mirror.mimic.multiplier) > 1e-6:
            rep.mismatches.append(
                Mismatch(
                    "gripper coupling",
                    f"{side}_gripper_mirror",
                    mirror.mimic.multiplier,
                    float(coupled[1]),
                    abs(coupled[1] - mirror.mimic.multiplier),
                    "ratio",
                )
            )


def _check_frames(
    robot: yourdfpy.URDF, m: _Model, rep: CheckReport, tol: Tolerances, samples: int, seed: int
) -> None:
    lo, hi = [], []
    for name in desc_mod.JOINT_NAMES:  # the common range: inside both models' limits
        j, jid = robot.joint_map[name], m.joints[name]
        r_m = m.model.jnt_range[jid] if m.model.jnt_limited[jid] else (-np.inf, np.inf)
        lo.append(max(j.limit.lower, r_m[0]))
        hi.append(min(j.limit.upper, r_m[1]))
    lo, hi = np.array(lo), np.array(hi)
    empty = [n for n, a, b in zip(desc_mod.JOINT_NAMES, lo, hi, strict=True) if a > b]
    if empty:
        rep.notes.append(f"frames not compared: the models' ranges do not overlap at {empty}")
        return
    rng = np.random.default_rng(seed)
    q = lo + rng.random((samples, len(lo))) * (hi - lo)
    frames = [f for f in m.bodies if f in robot.link_map]
    worst_pos, worst_rot = _worst_frame_errors(robot, m, q, frames)
    within_p, within_r = 0.0, 0.0
    for f in frames:
        for what, worst, t, unit in (
            ("frame position", worst_pos, tol.length, "m"),
            ("frame orientation", worst_rot, tol.angle, "rad"),
        ):
            size, k = worst[f]
            if size > t:
                rep.mismatches.append(
                    Mismatch(what, f, "FK (yourdfpy)", "mj_kinematics", size, unit,
                             f"worst of {samples} configurations: #{k}", round_list(q[k]))
                )
            elif unit == "m":
                within_p = max(within_p, size)
            else:
                within_r = max(within_r, size)
    missing = [
        f"{s}/{link}"
        for s in desc_mod.SIDES
        for link in COMPARED_LINKS
        if f"{s}/{link}" not in frames
    ]
    rep.notes.append(
        f"frames at {samples} seeded configurations ({len(frames)} frames"
        + (f"; not in both models: {missing}" if missing else "")
        + f"): largest difference within tolerance {within_p:.2g} m, {within_r:.2g} rad"
    )


def _worst_frame_errors(
    robot: yourdfpy.URDF, m: _Model, q: np.ndarray, frames: list[str]
) -> tuple[dict[str, tuple[float, int]], dict[str, tuple[float, int]]]:
    """Per frame, the largest position (m) and orientation (rad) difference between the
    URDF's and the MJCF's forward kinematics over the configurations `q`, and where."""
    names = _common_joints(robot, m)
    worst_pos = dict.fromkeys(frames, (0.0, -1))
    worst_rot = dict.fromkeys(frames, (0.0, -1))
    data = mujoco.MjData(m.model)
    for k, qk in enumerate(q):
        cfg = dict(zip(desc_mod.JOINT_NAMES, qk.tolist(), strict=True))
        robot.update_cfg(cfg)
        for name in names:  # the mirrored fingers follow their mimic in the MJCF too
            j = robot.joint_map[name]
            value = (
                cfg[j.mimic.joint] * j.mimic.multiplier + j.mimic.offset if j.mimic else cfg[name]
            )
            data.qpos[m.model.jnt_qposadr[m.joints[name]]] = value
        mujoco.mj_kinematics(m.model, data)
        for f in frames:
            T = np.array(robot.get_transform(f, desc_mod.ROOT_LINK))
            bid = m.bodies[f]
            dp = float(np.linalg.norm(T[:3, 3] - data.xpos[bid]))
            R = T[:3, :3].T @ data.xmat[bid].reshape(3, 3)
            dr = float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
            if dp > worst_pos[f][0]:
                worst_pos[f] = (dp, k)
            if dr > worst_rot[f][0]:
                worst_rot[f] = (dr, k)
    return worst_pos, worst_rot


def _velocity_summary(robot: yourdfpy.URDF) -> str:
    v = {
        robot.joint_map[n].limit.velocity
        for n in desc_mod.JOINT_NAMES
        if n.endswith(desc_mod.ARM_JOINTS)
    }
    g = {robot.joint_map[n].limit.velocity for n in desc_mod.JOINT_NAMES if n.endswith("gripper")}
    arm = ", ".join(f"{x:.4g}" for x in sorted(v))
    fingers = ", ".join(f"{x:.4g}" for x in sorted(g))
    return f"arm {arm} rad/s, fingers {fingers} m/s"
