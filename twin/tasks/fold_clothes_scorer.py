"""The Clothes-Folding rubric (the paper's four 25-point subgoals), computed from the
garment's vertices only (plain numpy, testable alone).

Every subgoal compares the garment with where its vertices would lie after that fold of
the flat garment (the layout at reset, `garment.py`'s frame: u across, v hem to
shoulders), a mirror image about the fold line in the table plane:

- `left_sleeve`, `right_sleeve` (latch): the sleeve mirrored about its side seam
  (u = -+W/2) onto the body. Latched, since the later folds carry the sleeves away.
- `first_fold` (latches): hem to shoulders, the hem half (v < 0) mirrored about v = 0.
- `second_fold` (judged on the present state, so it must hold at the end): the folded
  packet in half again, its crease (v = 0) onto the shoulders, about v = L/4; targets are
  the first fold's then the second's mirror images.

A subgoal holds when, over the vertices that fold moves (xy, metres): the mean distance
to their targets, and the mean over the moved part's outer edge (sleeve tip, hem, crease:
the edge that travels furthest), are within the tolerance (a dog-eared corner does not
undo a fold, an edge left behind does); at least `layered_frac` of them lie above the vertex
they were folded onto (by one vertex radius); no vertex is faster than `rest_speed`; and
no finger touches the garment. Tolerances are fractions of the garment's own lengths, so
they scale with it: `sleeve_frac` of the sleeve's length, `fold_frac` of the body length.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .garment import GarmentMesh

SUBGOALS = ("left_sleeve", "right_sleeve", "first_fold", "second_fold")


@dataclass(frozen=True)
class ClothesRubric:
    """Thresholds of the Clothes-Folding rubric (see the module docstring)."""

    sleeve_frac: float = 0.4  # sleeve tolerance = sleeve_frac * sleeve length (3 cm)
    fold_frac: float = 0.15  # garment-fold tolerance = fold_frac * body length (3 cm)
    layered_frac: float = 0.75
    rest_speed: float = 0.02  # m/s, fastest vertex

    def __post_init__(self):
        checks = (
            (0.05 <= self.sleeve_frac <= 1.0, f"sleeve_frac {self.sleeve_frac!r}: give 0.05 to 1"),
            (0.02 <= self.fold_frac <= 0.5, f"fold_frac {self.fold_frac!r}: give 0.02 to 0.5"),
            (0.0 <= self.layered_frac <= 1.0, f"layered_frac {self.layered_frac!r}: give 0 to 1"),
            (0.0 < self.rest_speed <= 1.0, f"rest_speed {self.rest_speed!r}: give (0, 1] m/s"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(f"fold_clothes rubric: {message}")


@dataclass(frozen=True)
class _Fold:
    """One subgoal's geometry: which vertices move, their targets, their partners below,
    and which of them make the moved part's outer edge."""

    moved: np.ndarray  # vertex indices
    target: np.ndarray  # (len(moved), 2) xy of the flat garment after the fold
    below: np.ndarray  # the vertex each moved one lies on after the fold
    edge: np.ndarray  # positions in `moved` of the outer edge
    tol: float


@dataclass
class SubgoalMeasure:
    dist: float  # mean xy distance of the moved vertices to their targets
    edge: float  # mean xy distance on the moved part's outer edge
    layered: float  # share of moved vertices above their partner
    tol: float

    def within(self, layered_frac: float, edge_share: float = 1.0) -> bool:
        """The rubric's test; `edge_share` < 1 holds the outer edge to that share of the
        tolerance (a stricter test, for an expert deciding whether to correct)."""
        return (self.dist <= self.tol and self.edge <= edge_share * self.tol
                and self.layered >= layered_frac)


@dataclass
class ClothesScorer:
    """Scores one episode: `reset(flat_vertices)`, then `update(...)` after every step."""

    mesh: GarmentMesh
    radius: float  # vertex collision radius (m): one layer is two radii thick
    rubric: ClothesRubric = field(default_factory=ClothesRubric)

    def __post_init__(self):
        self.reset(None)

    # --- episode ---------------------------------------------------------------------------
    def reset(self, flat_vertices: np.ndarray | None) -> None:
        """Forget latched subgoals; `flat_vertices` (N, 3) is the garment as laid out."""
        self.done = dict.fromkeys(SUBGOALS, False)
        self.best: dict[str, SubgoalMeasure] = {}  # the measure each subgoal latched with
        self.now: dict[str, SubgoalMeasure] = {}
        self.max_speed = 0.0
        self.held = False
        self._folds: dict[str, _Fold] = {}
        if flat_vertices is not None:
            self._folds = self._geometry(self._shape(flat_vertices))

    def update(self, t: float, vertices: np.ndarray, velocities: np.ndarray, held: bool) -> None:
        """Advance the rubric with the garment state at sim time `t` (s)."""
        v = self._check(vertices)
        speed = np.linalg.norm(np.asarray(velocities, dtype=np.float64), axis=1)
        self.max_speed = float(speed.max(initial=0.0))
        self.held = bool(held)
        still = self.max_speed <= self.rubric.rest_speed and not self.held
        for name in SUBGOALS:
            m = self.measure(name, v)
            self.now[name] = m
            ok = still and m.within(self.rubric.layered_frac)
            latches = name != "second_fold"
            if latches and self.done[name]:
                continue  # keep the measure it latched with
            if name == "second_fold":
                self.done[name] = ok
            elif ok:
                self.done[name] = True
            if ok:
                self.best[name] = m

    def measure(self, name: str, vertices: np.ndarray) -> SubgoalMeasure:
        f = self._folds[name]
        v = np.asarray(vertices, dtype=np.float64)
        d = np.linalg.norm(v[f.moved, :2] - f.target, axis=1)
        above = v[f.moved, 2] - v[f.below, 2] > self.radius
        return SubgoalMeasure(float(d.mean()), float(d[f.edge].mean()), float(above.mean()), f.tol)

    def targets(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The vertex indices the subgoal's fold moves and where it puts them (xy): what a
        correction should aim at."""
        f = self._folds[name]
        return f.moved, f.target

    # --- results ---------------------------------------------------------------------------
    @property
    def subgoals(self) -> dict[str, bool]:
        return dict(self.done)

    @property
    def score(self) -> float:
        return 25.0 * sum(self.done.values())

    def summary(self) -> dict[str, float]:
        """Flat and rounded, for an episode's summary: per subgoal its mean and edge
        distance, layering and tolerance (a latched subgoal as it latched, the others as
        they are now), then the garment's state now."""
        out: dict[str, float] = {}
        for name in SUBGOALS:
            m = self.best.get(name) if self.done[name] else self.now.get(name)
            if m is None:
                continue
            out[f"{name}_dist"] = round(m.dist, 4)
            out[f"{name}_edge"] = round(m.edge, 4)
            out[f"{name}_layered"] = round(m.layered, 3)
            out[f"{name}_tol"] = round(m.tol, 4)
        out["max_speed"] = round(self.max_speed, 4)
        out["held"] = float(self.held)
        return out

    # --- geometry --------------------------------------------------------------------------
    def _geometry(self, flat: np.ndarray) -> dict[str, _Fold]:
        mesh, s = self.mesh, self.mesh.shape
        xy = flat[:, :2]
        # The garment's frame in the world, from the flat layout (a rigid placement).
        i_l, i_r = mesh.index(0, s.body_rows), mesh.index(s.cols, s.body_rows)
        u = xy[i_r] - xy[i_l]
        u /= np.linalg.norm(u)
        v_axis = np.array([-u[1], u[0]])
        origin = xy[mesh.part == mesh.BODY].mean(axis=0)
        local = np.column_stack([(xy - origin) @ u, (xy - origin) @ v_axis])

        def world(lu, lv):
            return origin + np.outer(lu, u) + np.outer(lv, v_axis)

        folds: dict[str, _Fold] = {}
        seam = s.width / 2
        for name, part, sign in (
            ("left_sleeve", mesh.LEFT_SLEEVE, -1),
            ("right_sleeve", mesh.RIGHT_SLEEVE, 1),
        ):
            moved = np.flatnonzero(mesh.part == part)
            lu = 2 * sign * seam - local[moved, 0]
            tip_col = 0 if sign < 0 else s.cols
            seam_col = s.sleeve_cols if sign < 0 else s.cols - s.sleeve_cols
            below = mesh.indices(2 * seam_col - mesh.col[moved], mesh.row[moved])
            edge = np.flatnonzero(mesh.col[moved] == tip_col)
            folds[name] = _Fold(moved, world(lu, local[moved, 1]), below, edge,
                                self.rubric.sleeve_frac * s.sleeve_length)
        body = mesh.part == mesh.BODY
        half, quarter = s.body_rows // 2, s.body_rows // 4
        tol = self.rubric.fold_frac * s.length
        # First fold: the hem half onto the shoulder half, about row body_rows / 2.
        moved = np.flatnonzero(body & (mesh.row < half))
        below = mesh.indices(mesh.col[moved], s.body_rows - mesh.row[moved])
        edge = np.flatnonzero(mesh.row[moved] == 0)
        folds["first_fold"] = _Fold(moved, world(local[moved, 0], -local[moved, 1]), below, edge,
                                    tol)
        # Second fold: the packet's near half (rows whose first-fold image lies below
        # 3/4 of the body) over the line v = L/4, onto the far half.
        lv1 = np.abs(local[:, 1])  # the first fold's image (v >= 0)
        line = s.length / 4
        img_row = np.where(mesh.row < half, s.body_rows - mesh.row, mesh.row)
        moved = np.flatnonzero(body & (img_row < half + quarter))
        below = mesh.indices(mesh.col[moved], 2 * (half + quarter) - img_row[moved])
        edge = np.flatnonzero(img_row[moved] == half)  # the crease
        folds["second_fold"] = _Fold(moved, world(local[moved, 0], 2 * line - lv1[moved]), below,
                                     edge, tol)
        return folds

    def _shape(self, vertices: np.ndarray) -> np.ndarray:
        v = np.asarray(vertices, dtype=np.float64)
        n = len(self.mesh.vertices)
        if v.shape != (n, 3):
            raise ValueError(f"garment vertices have shape {v.shape}: expected ({n}, 3)")
        return v

    def _check(self, vertices: np.ndarray) -> np.ndarray:
        if not self._folds:
            raise ValueError("the clothes scorer has no flat garment: call reset(flat_vertices)")
        return self._shape(vertices)
