"""pick_vegetables: pick a cucumber and an eggplant from the upper layer of a basket and place
them on a plate (the paper's Vegetables-Picking; four 25-point subgoals).

Scene: a basket (floor, four walls) whose upper layer is a tray raised inside it, the two
vegetables lying on that tray, and a plate on the table in front of it. Everything is
grasped by contact and friction only (no welds, no attachment).

Rubric (from twin ground truth only, updated once per World.advance):
- grasp_<veg>: the vegetable is off every support (no contact with tray, basket, table or
  plate), at least `lift_height` above its starting height, and touched by both fingers of
  one gripper. Latches.
- place_<veg>: the vegetable rests on the plate: it touches the plate, its centre is within
  the plate's radius, no finger touches it, and it has settled (speed < `rest_speed`).
  Latches (a released vegetable lying on the plate counts, as a judge would score it).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .. import scene
from . import register
from .base import Task, TaskScore

VEGETABLES = ("cucumber", "eggplant")
SUBGOALS = ("grasp_cucumber", "place_cucumber", "grasp_eggplant", "place_eggplant")


@dataclass
class PickParams:
    # Basket (metres): outer half-sizes, and the height of the tray's top (the upper layer).
    basket_center: tuple[float, float] = (0.0, 0.63)
    basket_half: tuple[float, float] = (0.2, 0.11)
    basket_wall_height: float = 0.10
    tray_height: float = 0.08
    basket_rgba: tuple[float, float, float, float] = (0.55, 0.38, 0.2, 1.0)
    # Vegetables: cucumber a capsule, eggplant an ellipsoid (narrow enough for the gripper,
    # whose pads open to 6.9 cm).
    cucumber_radius: float = 0.018
    cucumber_half_length: float = 0.065  # of the cylindrical part
    cucumber_mass: float = 0.08
    cucumber_rgba: tuple[float, float, float, float] = (0.2, 0.55, 0.15, 1.0)
    eggplant_radii: tuple[float, float, float] = (0.07, 0.027, 0.024)
    eggplant_mass: float = 0.1
    eggplant_rgba: tuple[float, float, float, float] = (0.35, 0.1, 0.4, 1.0)
    friction: float = 1.0
    rolling_friction: float = 0.002  # metres (MuJoCo's rolling friction coefficient)
    # Plate on the table.
    plate_center: tuple[float, float] = (0.0, 0.37)
    plate_radius: float = 0.1
    plate_thickness: float = 0.012
    plate_rgba: tuple[float, float, float, float] = (0.92, 0.92, 0.9, 1.0)
    # Randomization (uniform, +-): positions in metres, yaw in radians.
    basket_jitter: float = 0.02
    vegetable_jitter: float = 0.015
    vegetable_yaw_jitter: float = 0.3
    plate_jitter: float = 0.03
    # Scorer thresholds.
    lift_height: float = 0.03
    rest_speed: float = 0.05

    def __post_init__(self):
        if not 0.0 < self.tray_height < self.basket_wall_height:
            raise ValueError("tray_height must lie between 0 and basket_wall_height (metres)")
        if 2 * max(self.cucumber_radius, self.eggplant_radii[1]) > 0.066:
            raise ValueError(
                "a vegetable wider than 6.6 cm does not fit the gripper: make it thinner"
            )


def _set_inertia(body, mass: float, diag) -> None:
    body.explicitinertial = True
    body.mass = mass
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = list(diag)


@register
class PickVegetablesTask(Task):
    name = "pick_vegetables"
    Params = PickParams
    prompt = "pick the cucumber and the eggplant from the basket and place them on the plate"

    # --- scene -----------------------------------------------------------------------------
    def build(self, spec: mujoco.MjSpec) -> None:
        self._build_basket(spec.worldbody)
        self._build_plate(spec.worldbody)
        self._build_vegetables(spec.worldbody)

    def _build_basket(self, wb: mujoco.MjsBody) -> None:
        """An open box on the table, with its upper layer (a tray) at tray_height."""
        p = self.params
        hx, hy = p.basket_half
        wall, h = 0.006, p.basket_wall_height
        basket = wb.add_body(name="basket", mocap=True, pos=[*p.basket_center, 0.0])
        box = mujoco.mjtGeom.mjGEOM_BOX
        rgba = list(p.basket_rgba)
        basket.add_geom(
            name="basket_floor", type=box, size=[hx, hy, 0.004], pos=[0, 0, 0.004], rgba=rgba
        )
        for name, size, pos in (
            ("basket_wall_front", [hx, wall, h / 2], [0, -hy + wall, h / 2]),
            ("basket_wall_back", [hx, wall, h / 2], [0, hy - wall, h / 2]),
            ("basket_wall_left", [wall, hy, h / 2], [-hx + wall, 0, h / 2]),
            ("basket_wall_right", [wall, hy, h / 2], [hx - wall, 0, h / 2]),
        ):
            basket.add_geom(name=name, type=box, size=size, pos=pos, rgba=rgba)
        # The upper layer: a tray filling the basket at tray_height.
        basket.add_geom(
            name="basket_tray",
            type=box,
            size=[hx - 2 * wall, hy - 2 * wall, 0.005],
            pos=[0, 0, p.tray_height - 0.005],
            rgba=[0.7, 0.55, 0.33, 1.0],
        )

    def _build_plate(self, wb: mujoco.MjsBody) -> None:
        p = self.params
        plate = wb.add_body(name="plate", mocap=True, pos=[*p.plate_center, 0.0])
        plate.add_geom(
            name="plate",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[p.plate_radius, p.plate_thickness / 2, 0],
            pos=[0, 0, p.plate_thickness / 2],
            rgba=list(p.plate_rgba),
        )

    def _build_vegetables(self, wb: mujoco.MjsBody) -> None:
        """A cucumber (capsule) and an eggplant (ellipsoid with a calyx), free bodies."""
        p = self.params
        # condim 6: torsional and rolling friction, or the round vegetables roll away on
        # the slightest push (real ones are not perfect solids of revolution).
        friction = [p.friction, 0.01, p.rolling_friction]
        cuc = wb.add_body(name="cucumber")
        cuc.add_freejoint(name="cucumber_joint")
        cuc.add_geom(
            name="cucumber",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[p.cucumber_radius, p.cucumber_half_length, 0],
            quat=[0.7071068, 0, 0.7071068, 0],
            rgba=list(p.cucumber_rgba),
            friction=friction,
            condim=6,
        )
        # The arm MJCF computes inertia only from geom groups 4-5: give it explicitly.
        r, hl, m = p.cucumber_radius, p.cucumber_half_length, p.cucumber_mass
        length = 2 * hl + 2 * r
        i_side = m * (3 * r * r + length**2) / 12
        _set_inertia(cuc, m, [m * r * r / 2, i_side, i_side])
        egg = wb.add_body(name="eggplant")
        egg.add_freejoint(name="eggplant_joint")
        egg.add_geom(
            name="eggplant",
            type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            size=list(p.eggplant_radii),
            rgba=list(p.eggplant_rgba),
            friction=friction,
            condim=6,
        )
        a, b, c = p.eggplant_radii
        m = p.eggplant_mass
        _set_inertia(
            egg, m, [m * (b * b + c * c) / 5, m * (a * a + c * c) / 5, m * (a * a + b * b) / 5]
        )
        # The green calyx at the stem end: looks only, no contacts, no mass.
        egg.add_geom(
            name="eggplant_calyx",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.012, 0.012, 0],
            pos=[p.eggplant_radii[0] - 0.004, 0, 0],
            quat=[0.7071068, 0, 0.7071068, 0],
            rgba=[0.25, 0.45, 0.15, 1.0],
            contype=0,
            conaffinity=0,
            density=0,
        )

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        gid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
        self._geom = {v: gid(v) for v in VEGETABLES}
        self._plate = gid("plate")
        self._supports = {gid("table"), gid("plate")} | {
            gid(n)
            for n in (
                "basket_floor",
                "basket_tray",
                "basket_wall_front",
                "basket_wall_back",
                "basket_wall_left",
                "basket_wall_right",
            )
        }
        self._fingers = [tuple(gid(n) for n in pair) for pair in scene.FINGER_GEOMS]
        self._finger_set = {g for pair in self._fingers for g in pair}
        self._body = {v: model.body(v).id for v in VEGETABLES}
        self._qadr = {v: model.jnt_qposadr[model.joint(f"{v}_joint").id] for v in VEGETABLES}
        self._dadr = {v: model.jnt_dofadr[model.joint(f"{v}_joint").id] for v in VEGETABLES}
        self._basket_mocap = model.body_mocapid[model.body("basket").id]
        self._plate_mocap = model.body_mocapid[model.body("plate").id]
        self._start_z = dict.fromkeys(VEGETABLES, 0.0)
        self._latched = dict.fromkeys(SUBGOALS, False)

    # --- episode ---------------------------------------------------------------------------
    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        p = self.params
        u = lambda a: rng.uniform(-a, a)  # noqa: E731
        bx, by = p.basket_center[0] + u(p.basket_jitter), p.basket_center[1] + u(p.basket_jitter)
        data.mocap_pos[self._basket_mocap] = [bx, by, 0.0]
        px, py = p.plate_center[0] + u(p.plate_jitter), p.plate_center[1] + u(p.plate_jitter)
        data.mocap_pos[self._plate_mocap] = [px, py, 0.0]
        # Cucumber on the left half of the tray (nearer the left arm), eggplant on the right,
        # long axes roughly along x so each arm grasps across them.
        half_x = p.basket_half[0] / 2
        for veg, side, z in (
            ("cucumber", -1.0, p.cucumber_radius),
            ("eggplant", +1.0, p.eggplant_radii[2]),
        ):
            x = bx + side * half_x + u(p.vegetable_jitter)
            y = by + u(p.vegetable_jitter)
            self.set_vegetable_pose(data, veg, (x, y, p.tray_height + z), u(p.vegetable_yaw_jitter))
            self._start_z[veg] = p.tray_height + z
        self._latched = dict.fromkeys(SUBGOALS, False)

    def set_vegetable_pose(self, data: mujoco.MjData, veg: str, pos, yaw: float = 0.0) -> None:
        """Put a vegetable at `pos` (m), long axis at `yaw` (rad) about the vertical, at rest
        (to construct states; call mj_forward or advance afterwards)."""
        if veg not in VEGETABLES:
            raise ValueError(f"unknown vegetable {veg!r}: use one of {VEGETABLES}")
        a, v = self._qadr[veg], self._dadr[veg]
        data.qpos[a : a + 3] = pos
        data.qpos[a + 3 : a + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        data.qvel[v : v + 6] = 0.0

    # --- scoring ---------------------------------------------------------------------------
    def _contacts(self, data: mujoco.MjData) -> dict[str, set[int]]:
        """For each vegetable, the geoms it touches now."""
        pairs = data.contact.geom[: data.ncon]
        touching = {}
        for veg, g in self._geom.items():
            a, b = pairs[:, 0], pairs[:, 1]
            touching[veg] = set(b[a == g].tolist()) | set(a[b == g].tolist())
        return touching

    def subgoals_now(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, bool]:
        """The rubric's conditions at this instant (before latching)."""
        p = self.params
        touching = self._contacts(data)
        plate_xy = data.mocap_pos[self._plate_mocap, :2]
        out = {}
        for veg in VEGETABLES:
            geoms = touching[veg]
            pos = data.xpos[self._body[veg]]
            held = any(f[0] in geoms and f[1] in geoms for f in self._fingers)
            free_of_support = not (geoms & self._supports)
            lifted = pos[2] > self._start_z[veg] + p.lift_height
            out[f"grasp_{veg}"] = bool(held and free_of_support and lifted)
            speed = np.linalg.norm(data.qvel[self._dadr[veg] : self._dadr[veg] + 3])
            out[f"place_{veg}"] = bool(
                self._plate in geoms
                and not (geoms & self._finger_set)
                and np.linalg.norm(pos[:2] - plate_xy) < p.plate_radius
                and speed < p.rest_speed
            )
        return out

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        for name, ok in self.subgoals_now(model, data).items():
            self._latched[name] = self._latched[name] or ok

    def score(self) -> TaskScore:
        subgoals = dict(self._latched)
        score = 25.0 * sum(subgoals.values())
        return TaskScore(score=float(score), subgoals=subgoals, success=bool(score >= 100.0))

    def ground_truth(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        gt = {}
        for veg in VEGETABLES:
            a = self._qadr[veg]
            gt[f"objects/{veg}/pose"] = data.qpos[a : a + 7].copy()
        for name, mid in (("basket", self._basket_mocap), ("plate", self._plate_mocap)):
            gt[f"objects/{name}/pose"] = np.concatenate([data.mocap_pos[mid], data.mocap_quat[mid]])
        gt["task/subgoals"] = np.array([self._latched[s] for s in SUBGOALS], dtype=bool)
        return gt

    def expert(self, world):
        from .pick_vegetables_expert import PickVegetablesExpert

        return PickVegetablesExpert(world)


TASK = PickVegetablesTask
