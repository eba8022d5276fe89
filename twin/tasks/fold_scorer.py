"""The fold rubric, computed from the cloth's vertices only (plain numpy, testable alone).

The cloth is a grid of `nx` x `ny` vertices, row-major with the y index fastest: vertex
`k = i * ny + j`, `i` across the cloth (along the near edge), `j` from the near edge
(`j = 0`, the robot's side) to the far edge (`j = ny - 1`). Folding in half maps vertex
`(i, j)` onto its mirror `(i, ny - 1 - j)`.

Subgoals (50 points each; success = 100):

- `grasp_lift` (latches): at least `lift_min_vertices` near-edge vertices more than
  `lift_height` above the table, continuously for `lift_hold_s`. A released edge falls
  3 cm in 80 ms, so a lift sustained for 0.2 s means something holds it; a cloth lying
  on itself is only two radii (about 8 mm) high.
- `fold` (judged on the present state, so it must hold at the end):
  * aligned: each near corner within `align_tol` of its far corner, and the mirrored
    vertex pairs within `align_tol` of each other on average (xy). `align_tol` is a
    fraction of the cloth's depth L along the fold (15% of L: 3 cm on a 20 cm cloth),
    so it scales with the cloth;
  * halved, not bunched: the footprint (area of the xy convex hull) is between
    `area_lo` and `area_hi` of the flat footprint (a clean fold gives 0.5; a crumpled
    cloth much less, a fold that did not carry over much more);
  * two layers: in at least `layered_frac` of the mirrored pairs the near-half vertex
    lies on top of its far-half partner (higher by at least one vertex radius);
  * at rest: no vertex faster than `rest_speed`, and not held (no finger touches it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SUBGOALS = ("grasp_lift", "fold")


@dataclass(frozen=True)
class FoldRubric:
    """Thresholds of the fold rubric (see the module docstring for why each value)."""

    lift_height: float = 0.03  # m above the table
    lift_min_vertices: int = 2
    lift_hold_s: float = 0.2
    align_frac: float = 0.15  # align_tol = align_frac * cloth depth along the fold
    area_lo: float = 0.35
    area_hi: float = 0.65
    layered_frac: float = 0.75
    rest_speed: float = 0.02  # m/s, fastest vertex


def convex_hull_area(xy: np.ndarray) -> float:
    """Area of the convex hull of 2D points (Andrew's monotone chain, shoelace formula)."""
    pts = np.unique(np.asarray(xy, dtype=np.float64), axis=0)
    if len(pts) < 3:
        return 0.0

    def half(points):
        chain: list[np.ndarray] = []
        for p in points:
            while len(chain) >= 2:
                a, b = chain[-2], chain[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > 0:
                    break
                chain.pop()
            chain.append(p)
        return chain[:-1]

    hull = np.array(half(pts) + half(pts[::-1]))
    x, y = hull[:, 0], hull[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass
class FoldMeasures:
    """What the fold check measured on one state (all lengths in metres)."""

    corner_dist: tuple[float, float]
    pair_dist_mean: float
    area_ratio: float
    layered: float
    max_speed: float
    held: bool
    align_tol: float

    def aligned(self) -> bool:
        return max(self.corner_dist) <= self.align_tol and self.pair_dist_mean <= self.align_tol

    def summary(self) -> dict[str, float]:
        """Flat and rounded, for an episode's summary: the worst corner, sub-mm lengths."""
        return {
            "corner_dist": round(max(self.corner_dist), 4),
            "pair_dist_mean": round(self.pair_dist_mean, 4),
            "align_tol": round(self.align_tol, 4),
            "area_ratio": round(self.area_ratio, 3),
            "layered": round(self.layered, 3),
            "max_speed": round(self.max_speed, 4),
            "held": float(self.held),
        }


@dataclass
class FoldScorer:
    """Scores one episode: `reset(...)` with the flat cloth, then `update(...)` per step."""

    nx: int
    ny: int
    radius: float  # vertex collision radius (m): the layer thickness is two radii
    table_z: float = 0.0
    rubric: FoldRubric = field(default_factory=FoldRubric)

    def __post_init__(self):
        if self.nx < 2 or self.ny < 3:
            raise ValueError(f"cloth grid {self.nx}x{self.ny}: need at least 2x3 vertices")
        j = np.arange(self.ny // 2)  # the near half; an odd middle row is the fold line
        i = np.arange(self.nx)
        self._near = (i[:, None] * self.ny + j[None, :]).ravel()
        self._mirror = (i[:, None] * self.ny + (self.ny - 1 - j)[None, :]).ravel()
        self._near_edge = i * self.ny
        self._corners = ((0, self.ny - 1), ((self.nx - 1) * self.ny, self.nx * self.ny - 1))
        self.reset(None)

    # --- episode ---------------------------------------------------------------------------
    def reset(self, flat_vertices: np.ndarray | None) -> None:
        """Forget latched subgoals; `flat_vertices` (N, 3) is the cloth as laid out."""
        self.grasp_lift = False
        self._lift_since: float | None = None
        self._fold = False
        self.measures: FoldMeasures | None = None
        if flat_vertices is not None:
            v = self._shape(flat_vertices)
            self.flat_area = convex_hull_area(v[:, :2])
            near, far = v[self._near_edge], v[self._near_edge + self.ny - 1]
            self.depth = float(np.mean(np.linalg.norm(far[:, :2] - near[:, :2], axis=1)))

    def update(self, t: float, vertices: np.ndarray, velocities: np.ndarray, held: bool) -> None:
        """Advance the rubric with the cloth state at sim time `t` (s)."""
        v = self._check(vertices)
        lifted = np.count_nonzero(v[self._near_edge, 2] - self.table_z > self.rubric.lift_height)
        if lifted >= self.rubric.lift_min_vertices:
            if self._lift_since is None:
                self._lift_since = t
            if t - self._lift_since >= self.rubric.lift_hold_s - 1e-9:
                self.grasp_lift = True
        else:
            self._lift_since = None
        self.measures = self.measure(v, velocities, held)
        self._fold = self.folded(self.measures)

    # --- the fold check --------------------------------------------------------------------
    def measure(self, vertices: np.ndarray, velocities: np.ndarray, held: bool) -> FoldMeasures:
        v = self._check(vertices)
        near, far = v[self._near], v[self._mirror]
        corner = tuple(float(np.linalg.norm(v[a, :2] - v[b, :2])) for a, b in self._corners)
        speed = np.linalg.norm(np.asarray(velocities, dtype=np.float64), axis=1)
        return FoldMeasures(
            corner_dist=corner,
            pair_dist_mean=float(np.mean(np.linalg.norm(near[:, :2] - far[:, :2], axis=1))),
            area_ratio=convex_hull_area(v[:, :2]) / self.flat_area,
            layered=float(np.mean(near[:, 2] - far[:, 2] > self.radius)),
            max_speed=float(speed.max(initial=0.0)),
            held=bool(held),
            align_tol=self.rubric.align_frac * self.depth,
        )

    def folded(self, m: FoldMeasures) -> bool:
        r = self.rubric
        return (
            m.aligned()
            and r.area_lo <= m.area_ratio <= r.area_hi
            and m.layered >= r.layered_frac
            and m.max_speed <= r.rest_speed
            and not m.held
        )

    @property
    def subgoals(self) -> dict[str, bool]:
        return {"grasp_lift": self.grasp_lift, "fold": self._fold}

    @property
    def score(self) -> float:
        return 50.0 * self.grasp_lift + 50.0 * self._fold

    def _shape(self, vertices: np.ndarray) -> np.ndarray:
        v = np.asarray(vertices, dtype=np.float64)
        if v.shape != (self.nx * self.ny, 3):
            raise ValueError(
                f"cloth vertices have shape {v.shape}: expected ({self.nx * self.ny}, 3)"
            )
        return v

    def _check(self, vertices: np.ndarray) -> np.ndarray:
        if not hasattr(self, "flat_area"):
            raise ValueError("the fold scorer has no flat cloth: call reset(flat_vertices)")
        return self._shape(vertices)
