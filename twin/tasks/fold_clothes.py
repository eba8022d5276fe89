"""fold_clothes: fold a T-shirt with both arms (the paper's Clothes-Folding, its training
task; four 25-point subgoals: left sleeve, right sleeve, first and second garment fold).

Scene: a MuJoCo flex cloth made from the twin's own garment mesh (`garment.py`: a vertex
grid masked to a body and two sleeves, union-jack triangles), lying flat on the table
between the arms, the hem toward the head camera (low y), the left sleeve on the left
arm's side (-x). Gray by default. Contact, solver and edge settings are the fold cloth's
(`fold.py`): stiff contact for a friction grasp, edge-length equalities (no stretch),
self-collision (folded layers must not sink through each other). Grasped by friction only.

Randomization (seeded): the garment's centre moves by up to `jitter_xy` in x and y and
it turns by up to `jitter_yaw` about the vertical (uniform).

Rubric: see `fold_clothes_scorer`. Ground truth: `cloth/vertices` (N, 3),
`cloth/velocities` (N, 3), `cloth/flat_vertices` (N, 3, the garment as laid out at
reset), `garment/col`, `garment/row`, `garment/part` (N, the mesh's grid coordinates and
parts), `task/subgoals` (bool[4]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from . import register
from .base import TaskScore
from .flex_cloth import ClothTask, FlexCloth
from .fold import TABLE_Z
from .fold_clothes_scorer import SUBGOALS, ClothesRubric, ClothesScorer
from .garment import TShirt, make_mesh

if TYPE_CHECKING:
    from .base import WorldView

PREFIX = "garment/"  # names of the garment's flex, mesh and vertex bodies


@dataclass
class ClothesParams:
    """The garment and its variation."""

    rgba: tuple[float, float, float, float] = (0.55, 0.55, 0.57, 1.0)  # gray (the paper's)
    shape: TShirt = field(default_factory=TShirt)
    mass: float = 0.07  # whole garment, kg (about the fold cloth's mass per vertex)
    friction: float = 1.0
    radius: float = 0.004  # vertex collision radius (half a layer's thickness), m
    edge_damping: float = 0.01
    center: tuple[float, float] = (0.0, 0.50)  # the body's centre on the table
    jitter_xy: float = 0.02
    jitter_yaw: float = math.radians(8.0)
    rubric: ClothesRubric = field(default_factory=ClothesRubric)

    def __post_init__(self):
        checks = (
            (0.01 <= self.mass <= 0.5, f"mass {self.mass!r}: give 0.01 to 0.5 kg"),
            (0.05 <= self.friction <= 3.0, f"friction {self.friction!r}: give 0.05 to 3"),
            (0.002 <= self.radius <= 0.006, f"radius {self.radius!r}: give 0.002 to 0.006 m"),
            (self.edge_damping >= 0.0, f"edge_damping {self.edge_damping!r}: give >= 0"),
            (0.0 <= self.jitter_xy <= 0.05, f"jitter_xy {self.jitter_xy!r}: give 0 to 0.05 m"),
            (0.0 <= self.jitter_yaw <= 0.3, f"jitter_yaw {self.jitter_yaw!r}: give 0 to 0.3 rad"),
            (
                len(self.rgba) == 4 and all(0.0 <= c <= 1.0 for c in self.rgba),
                f"rgba {self.rgba!r}: give four values in [0, 1]",
            ),
            (len(self.center) == 2, f"center {self.center!r}: give (x, y) in metres"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(f"fold_clothes params: {message}")


@register
class FoldClothesTask(ClothTask):
    name = "fold_clothes"
    Params = ClothesParams
    prompt = "fold the t-shirt"

    def __init__(self, params=None):
        super().__init__(params)
        self.mesh = make_mesh(self.params.shape)

    # --- scene -----------------------------------------------------------------------------
    def build(self, spec: mujoco.MjSpec) -> None:
        # A flexcomp finds a mesh asset by name only in a bare spec (the scene's, read from
        # a file, looks for a file of that name): build it in one and attach that.
        p = self.params
        child = mujoco.MjSpec()
        mesh = child.add_mesh(name="mesh")
        mesh.uservert = self.mesh.vertices.ravel().tolist()
        mesh.userface = self.mesh.triangles.ravel().tolist()
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # flat: no volume
        flex = child.worldbody.make_flex(
            "cloth",
            type="mesh",
            dim=2,
            mesh="mesh",
            radius=p.radius,
            mass=p.mass,  # shared equally by the vertices
            equality=1,  # edges keep their length: cloth does not stretch
            pos=[p.center[0], p.center[1], TABLE_Z + 0.95 * p.radius],
        )
        flex.condim = 3
        flex.friction = [p.friction, 0.005, 0.0001]
        flex.solref = [0.01, 1.0]  # the fold cloth's stiff, nearly hard contact
        flex.solimp = [0.95, 0.99, 0.001, 0.5, 2.0]
        flex.edgedamping = p.edge_damping
        flex.selfcollide = mujoco.mjtFlexSelf.mjFLEXSELF_AUTO
        flex.rgba = list(p.rgba)
        spec.attach(child, frame=spec.worldbody.add_frame(), prefix=PREFIX)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.cloth = FlexCloth(model, PREFIX + "cloth", what="garment")
        self._body_pos0 = self.cloth.rest
        expected = self.mesh.vertices[:, :2] + self.params.center
        if self.cloth.vnum != len(expected) or not np.allclose(
            self._body_pos0[:, :2], expected, atol=1e-6
        ):
            raise ValueError("the garment flex does not keep the mesh's vertex order")
        self.scorer = ClothesScorer(self.mesh, self.params.radius, self.params.rubric)
        self._flat = self._body_pos0.copy()

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        p = self.params
        dx, dy = rng.uniform(-p.jitter_xy, p.jitter_xy, size=2)
        yaw = rng.uniform(-p.jitter_yaw, p.jitter_yaw)
        self.yaw = yaw
        self._flat = self.layout(dx, dy, yaw)
        self.place(data, self._flat)
        self.scorer.reset(self._flat)

    def layout(self, dx: float = 0.0, dy: float = 0.0, yaw: float = 0.0) -> np.ndarray:
        """The flat garment's vertices (N, 3), its centre moved by (dx, dy), turned by yaw."""
        p = self.params
        c, s = math.cos(yaw), math.sin(yaw)
        local = self.mesh.vertices
        return np.column_stack(
            [
                p.center[0] + dx + c * local[:, 0] - s * local[:, 1],
                p.center[1] + dy + s * local[:, 0] + c * local[:, 1],
                self._body_pos0[:, 2],
            ]
        )

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.scorer.update(data.time, self.vertices(data), self.velocities(data), self.held(data))

    def score(self) -> TaskScore:
        score = self.scorer.score
        return TaskScore(score, self.scorer.subgoals, score >= 100.0, self.scorer.summary())

    # --- ground truth ----------------------------------------------------------------------
    def ground_truth(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        done = self.scorer.subgoals
        return {
            "cloth/vertices": self.vertices(data),
            "cloth/velocities": self.velocities(data),
            "cloth/flat_vertices": self._flat.copy(),
            "garment/col": self.mesh.col.copy(),
            "garment/row": self.mesh.row.copy(),
            "garment/part": self.mesh.part.copy(),
            "task/subgoals": np.array([done[n] for n in SUBGOALS]),
        }

    def expert(self, world: WorldView):
        from .fold_clothes_expert import ClothesExpert

        return ClothesExpert(world, self.mesh, self.scorer)


TASK = FoldClothesTask
