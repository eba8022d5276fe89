"""A results spec (`configs/results/*.yaml`, `stack results --spec`): the table's rows
(a policy and how it sees depth), its tasks, the seeds every row runs, the paper's numbers
to print beside ours, the paired comparisons and the modality analysis.

Loaded strictly through stack/config (an unknown key or a wrong type is one line naming
the file and the key); each part checks itself in `__post_init__` (a ValueError, one line
with the fix), and `ResultsSpec` checks that every row and task it names exists.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from stack import config

# A row's depth model -> the twin's depth noise (twin/depth_noise.py DepthNoise), as --sets.
# "truth" is the renderer's depth where the camera can read (its 0.07-3 m range), with
# none of its noise, edge, dark, far or speckle losses: the renderer's raw `clean` depth
# reports the fingers 3 cm from a wrist camera, which the depth monitor rightly fails
# (robots/aloha/README.md), so a `clean` row would run with z_mod = 0 throughout.
_NOISELESS = ("axial_noise", "quantization", "edge_dropout", "edge_noise", "dark_dropout",
              "far_dropout", "speckle_dropout")
_MODEL = "robot.twin.depth_noise.model"
DEPTH_MODELS = {
    "pseudo": [f"{_MODEL}=pseudo"],
    "camera": [f"{_MODEL}=camera"],
    "truth": [f"{_MODEL}=camera",
              *(f"robot.twin.depth_noise.params.{k}=0.0" for k in _NOISELESS)],
}
# The bar: at fewer rollouts per cell an interval cannot separate the rows.
MIN_ROLLOUTS = 40
_ID = re.compile(r"[a-z][a-z0-9_]*")


def _check_id(what: str, value: str) -> None:
    if not _ID.fullmatch(value):
        raise ValueError(f"{what} '{value}' must be lower-case letters, digits and _ "
                         "(it names the cell's folder)")


@dataclass(frozen=True)
class Row:
    """One line of the table: a policy and what it sees of depth."""

    id: str
    label: str
    # a checkpoint path (relative to where the command runs, as `stack eval --policy`),
    # a policy config name, or per task id its own policy
    policy: str | dict[str, str]
    depth: bool
    depth_model: Literal["pseudo", "camera", "truth"] | None = None  # with depth: which
    faults: list[str] = field(default_factory=list)  # `--fault` specs, DESIGN.md s.7
    overrides: list[str] = field(default_factory=list)  # `--set` for this row's cells

    def __post_init__(self) -> None:
        _check_id("row id", self.id)
        if self.depth and self.depth_model is None:
            raise ValueError(f"row {self.id}: depth: true needs depth_model: pseudo, camera "
                             "or truth")
        if not self.depth and self.depth_model is not None:
            raise ValueError(f"row {self.id}: depth_model {self.depth_model} with depth: "
                             "false sees no depth: drop depth_model or set depth: true")
        if not self.depth and any(f.startswith("depth:") for f in self.faults):
            raise ValueError(f"row {self.id}: a depth fault with depth: false has no depth "
                             "to act on: drop the fault or set depth: true")

    def policy_for(self, task_id: str) -> str:
        if isinstance(self.policy, str):
            return self.policy
        return self.policy[task_id]

    def set_overrides(self) -> list[str]:
        """The `--set`s that make this row: its depth model, then its own."""
        model = DEPTH_MODELS[self.depth_model] if self.depth_model else []
        return [*model, *self.overrides]


@dataclass(frozen=True)
class TaskEntry:
    """One task of the table: a twin task, or the fold over a fabric selection."""

    id: str
    task: str
    label: str
    fabrics: str | None = None  # `stack eval --fabrics`: all, eval, val, train, NAME,NAME
    # seeds per cell (per fabric, with fabrics); default: the spec's episodes
    episodes: int | None = None
    overrides: list[str] = field(default_factory=list)  # `--set` for this task's cells

    def __post_init__(self) -> None:
        _check_id("task id", self.id)
        if self.episodes is not None and self.episodes < 1:
            raise ValueError(f"task {self.id}: episodes must be at least 1, got {self.episodes}")


@dataclass(frozen=True)
class Comparison:
    """A paired comparison: row a against row b on the same seeds, in every task."""

    name: str
    a: str
    b: str

    def __post_init__(self) -> None:
        if self.a == self.b:
            raise ValueError(f"comparison '{self.name}' compares row {self.a} with itself: "
                             "name two rows")


@dataclass(frozen=True)
class DepthPair:
    with_depth: str
    without_depth: str


@dataclass(frozen=True)
class Modality:
    """The modality analysis: CoRE-VLA with and without depth, the naive-depth model's
    drop, and the rows whose score is drawn against their share of frames with depth."""

    core: DepthPair
    naive: DepthPair | None = None
    curve: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Paper:
    note: str  # where the numbers come from (setting, n)
    # per row id, per task id: [score, success %]
    rows: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)


@dataclass(frozen=True)
class ResultsSpec:
    title: str
    seed: int  # the first seed: seed .. seed + episodes - 1, the same for every row
    episodes: int  # per cell (per fabric for a task with fabrics)
    tasks: list[TaskEntry]
    rows: list[Row]
    robot: str = "aloha_twin"
    # a cell with fewer rollouts is refused; only a smoke test of the machinery lowers it
    min_rollouts: int = MIN_ROLLOUTS
    overrides: list[str] = field(default_factory=list)  # `--set` for every cell
    comparisons: list[Comparison] = field(default_factory=list)
    modality: Modality | None = None
    paper: Paper | None = None

    def __post_init__(self) -> None:
        if not 0 <= self.seed < 2**31 - 10**6:
            raise ValueError(f"seed must be in [0, 2^31 - 10^6), got {self.seed}")
        if self.episodes < 1 or self.min_rollouts < 1:
            raise ValueError("episodes and min_rollouts must be at least 1")
        if not self.tasks or not self.rows:
            raise ValueError("give at least one task and one row")
        for what, ids in (("row", [r.id for r in self.rows]),
                          ("task", [t.id for t in self.tasks])):
            twice = sorted({i for i in ids if ids.count(i) > 1})
            if twice:
                raise ValueError(f"{what} id '{twice[0]}' is given twice: ids must be unique")
        rows, tasks = {r.id for r in self.rows}, {t.id for t in self.tasks}
        for r in self.rows:
            if isinstance(r.policy, dict) and set(r.policy) != tasks:
                raise ValueError(f"row {r.id}: a policy per task must name each task id "
                                 f"({', '.join(sorted(tasks))}), got {', '.join(sorted(r.policy))}")
        named = [(f"comparison '{c.name}'", x) for c in self.comparisons for x in (c.a, c.b)]
        if self.modality is not None:
            m = self.modality
            pairs = [("modality.core", m.core), ("modality.naive", m.naive)]
            named += [(where, x) for where, p in pairs if p
                      for x in (p.with_depth, p.without_depth)]
            named += [("modality.curve", x) for x in m.curve]
        if self.paper is not None:
            named += [("paper.rows", x) for x in self.paper.rows]
            for rid, per_task in self.paper.rows.items():
                for tid in per_task:
                    if tid not in tasks:
                        raise ValueError(f"paper.rows.{rid}: no task '{tid}' in tasks "
                                         f"({', '.join(sorted(tasks))})")
        for where, rid in named:
            if rid not in rows:
                raise ValueError(f"{where}: no row '{rid}' in rows ({', '.join(sorted(rows))})")

    def episodes_of(self, task: TaskEntry) -> int:
        return task.episodes or self.episodes

    def seeds(self, task: TaskEntry) -> list[int]:
        """The seeds every row runs in `task` (on each fabric, with fabrics)."""
        return [self.seed + i for i in range(self.episodes_of(task))]

    def row(self, rid: str) -> Row:
        return next(r for r in self.rows if r.id == rid)


def load(path: Path) -> ResultsSpec:
    """The spec at `path`; bad input is one line (a UserError) naming the file and fix."""
    return config.load(ResultsSpec, Path(path))
