"""fold: fold a cloth in half with both arms (the paper's Fabric-Folding; two 50-point
subgoals: grasp and lift the edge, complete the fold).

Scene: a MuJoCo flex cloth (`make_flex`, the MjSpec form of `<flexcomp type="grid"
dim="2">`) lying flat on the table between the two arms. Its cells are split along the
diagonal that points at the centre of the cloth (a "union jack"), so all four corners are
braced alike and the default 8 x 8 cells are mirror-symmetric: the grid's own split runs
every diagonal one way, which leaves two corners held by two edges, and those sag when
carried. Every vertex is a body with three slide joints; edges are held at their rest
length by equality constraints (a cloth does not stretch), bending is optional
(`FoldParams.bending`, Young's modulus of a thin shell). It touches the table through one
sphere per vertex rather than its triangles (`cloth_contact.py`: a quarter of the
contacts). The cloth collides with itself (`selfcollide auto`): without it a folded half
sinks through the bottom layer (DESIGN.md section 13). It is grasped by friction only.

Frame: the near edge is the one toward the head camera (low y); the fold carries the near
edge onto the far edge (+y), both arms taking one near corner each.

Randomization (seeded): the cloth's centre moves by up to `jitter_xy` in x and y and it
turns by up to `jitter_yaw` about the vertical (uniform).

Rubric: see `fold_scorer` (subgoals `grasp_lift`, latched, and `fold`, judged on the
present state). Ground truth: `cloth/vertices` (N, 3), `cloth/velocities` (N, 3),
`cloth/grid` (nx, ny), `cloth/flat_vertices` (N, 3, the cloth as laid out at reset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .. import scene
from . import register
from .base import TaskScore
from .cloth_contact import TABLE_CONTACT_MODES, touch_table_by_vertex
from .cloth_texture import ClothTexture
from .flex_cloth import ClothTask, FlexCloth
from .fold_scorer import FoldRubric, FoldScorer

if TYPE_CHECKING:
    from .base import WorldView

TABLE_Z = scene.TABLE_CENTER[2] + scene.TABLE_HALF[2]


@dataclass
class FoldParams:
    """The cloth and its variation; every field can change for zero-shot fabric variants
    (the named ones: configs/fabrics.yaml, read by `fabrics.py`)."""

    rgba: tuple[float, float, float, float] = (0.25, 0.42, 0.72, 1.0)  # a solid cloth's colour
    texture: ClothTexture | None = None  # a printed pattern instead (cloth_texture.py)
    size: float = 0.20  # width along the near edge (x), metres
    aspect: float = 1.0  # depth along the fold direction (y) / width; 1 = square
    grid: int = 9  # vertices per side: 9 keeps the scene faster than real time
    mass: float = 0.05  # whole cloth, kg (a 0.2 kg cloth slips out of the fingers)
    friction: float = 1.0  # sliding friction (0.3 mostly slips: grip force is 1-4 N)
    bending: float = 0.0  # Young's modulus for bending (Pa), 0 = limp
    bending_thickness: float = 0.001  # shell thickness for the bending model, metres
    radius: float = 0.004  # vertex/element collision radius (half the cloth thickness), m
    edge_damping: float = 0.01
    # How the cloth touches the table: "vertex", one contact per vertex (cloth_contact.py:
    # the same resting and sliding, ~1.3x cheaper physics), or "element", one at each corner
    # of every triangle (the flex's own, before; the shipped checkpoint's demos used it).
    table_contact: str = "vertex"
    center: tuple[float, float] = (0.0, 0.50)  # on the table, between the two arm bases
    jitter_xy: float = 0.02  # uniform +- offset of the centre, metres
    jitter_yaw: float = math.radians(8.0)  # uniform +- turn about z, radians
    rubric: FoldRubric = FoldRubric()

    def __post_init__(self):
        checks = (
            (0.12 <= self.size <= 0.30, f"size {self.size!r}: give 0.12 to 0.30 m"),
            (0.6 <= self.aspect <= 1.5, f"aspect {self.aspect!r}: give 0.6 to 1.5"),
            (
                isinstance(self.grid, int) and 5 <= self.grid <= 16,
                f"grid {self.grid!r}: give an integer 5 to 16 (9 or 10 run in real time)",
            ),
            (0.005 <= self.mass <= 0.5, f"mass {self.mass!r}: give 0.005 to 0.5 kg"),
            (0.05 <= self.friction <= 3.0, f"friction {self.friction!r}: give 0.05 to 3"),
            (0.0 <= self.bending <= 1e7, f"bending {self.bending!r}: give 0 to 1e7 Pa"),
            (
                0.0 < self.bending_thickness <= 0.01,
                f"bending_thickness {self.bending_thickness!r}: give (0, 0.01] m",
            ),
            (0.001 <= self.radius <= 0.008, f"radius {self.radius!r}: give 0.001 to 0.008 m"),
            (self.edge_damping >= 0.0, f"edge_damping {self.edge_damping!r}: give >= 0"),
            (
                self.table_contact in TABLE_CONTACT_MODES,
                f"table_contact {self.table_contact!r}: give "
                + " or ".join(TABLE_CONTACT_MODES),
            ),
            (0.0 <= self.jitter_xy <= 0.05, f"jitter_xy {self.jitter_xy!r}: give 0 to 0.05 m"),
            (0.0 <= self.jitter_yaw <= 0.5, f"jitter_yaw {self.jitter_yaw!r}: give 0 to 0.5 rad"),
            (
                len(self.rgba) == 4 and all(0.0 <= c <= 1.0 for c in self.rgba),
                f"rgba {self.rgba!r}: give four values in [0, 1]",
            ),
            (len(self.center) == 2, f"center {self.center!r}: give (x, y) in metres"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(f"fold params: {message}")

    @property
    def depth(self) -> float:
        return self.size * self.aspect


@register
class FoldTask(ClothTask):
    name = "fold"
    Params = FoldParams
    prompt = "fold the cloth in half"

    # --- scene -----------------------------------------------------------------------------
    def build(self, spec: mujoco.MjSpec) -> None:
        p = self.params
        n = p.grid
        rest_z = TABLE_Z + 0.95 * p.radius  # where a vertex settles on the table
        flex = spec.worldbody.make_flex(
            "cloth",
            type="grid",
            dim=2,
            count=[n, n, 1],
            spacing=[p.size / (n - 1), p.depth / (n - 1), p.size / (n - 1)],
            radius=p.radius,
            mass=p.mass,
            equality=1,  # edges keep their length: cloth does not stretch
            pos=[p.center[0], p.center[1], rest_z],
        )
        flex.elem = _union_jack(n).ravel().tolist()
        flex.condim = 3
        flex.friction = [p.friction, 0.005, 0.0001]
        # Stiff, nearly hard contact: the grasp probe of DESIGN.md section 13.
        flex.solref = [0.01, 1.0]
        flex.solimp = [0.95, 0.99, 0.001, 0.5, 2.0]
        flex.edgedamping = p.edge_damping
        flex.selfcollide = mujoco.mjtFlexSelf.mjFLEXSELF_AUTO
        flex.rgba = list(p.rgba)
        if p.texture is not None:
            p.texture.apply(spec, flex, n, n)
        if p.bending > 0.0:
            flex.elastic2d = 1  # bending only; stretch is held by the edge equalities
            flex.young = p.bending
            flex.poisson = 0.3
            flex.thickness = p.bending_thickness
        if p.table_contact == "vertex":
            touch_table_by_vertex(spec, flex)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.cloth = FlexCloth(model, "cloth")
        self._body_pos0 = self.cloth.rest
        self.scorer = FoldScorer(
            self.params.grid, self.params.grid, self.params.radius, TABLE_Z, self.params.rubric
        )
        self._flat = self._body_pos0.copy()

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        p = self.params
        dx, dy = rng.uniform(-p.jitter_xy, p.jitter_xy, size=2)
        yaw = rng.uniform(-p.jitter_yaw, p.jitter_yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        local = self._body_pos0 - [p.center[0], p.center[1], 0.0]
        placed = np.column_stack(
            [
                p.center[0] + dx + c * local[:, 0] - s * local[:, 1],
                p.center[1] + dy + s * local[:, 0] + c * local[:, 1],
                self._body_pos0[:, 2],
            ]
        )
        self.place(data, placed)
        self.yaw = yaw
        self._flat = placed
        self.scorer.reset(placed)

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.scorer.update(data.time, self.vertices(data), self.velocities(data), self.held(data))

    def score(self) -> TaskScore:
        score = self.scorer.score
        m = self.scorer.measures
        measures = {} if m is None else m.summary()
        return TaskScore(score, self.scorer.subgoals, score >= 100.0, measures)

    # --- ground truth ----------------------------------------------------------------------
    def ground_truth(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        n = self.params.grid
        return {
            "cloth/vertices": self.vertices(data),
            "cloth/velocities": self.velocities(data),
            "cloth/grid": np.array([n, n]),
            "cloth/flat_vertices": self._flat.copy(),
        }

    def expert(self, world: WorldView):
        from .fold_expert import FoldExpert

        return FoldExpert(world)


def _union_jack(n: int) -> np.ndarray:
    """(2 (n-1)^2, 3) triangles of an n x n vertex grid (vertex i * n + j at column i, row
    j, as the grid flexcomp numbers them), two per cell, split along the diagonal that
    points at the centre of the cloth in the cell's quadrant: every corner vertex is then
    the end of a diagonal, and with an even number of cells the cloth is mirror-symmetric."""
    faces = []
    mid = (n - 1) / 2
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1
            if (i + 0.5 - mid) * (j + 0.5 - mid) >= 0:  # lower-left or upper-right quadrant
                faces += [(a, b, c), (a, c, d)]
            else:
                faces += [(a, b, d), (b, c, d)]
    return np.array(faces, dtype=np.int64)


TASK = FoldTask
