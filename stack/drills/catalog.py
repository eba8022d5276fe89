"""The fault-drill catalog (`configs/drills.yaml`), read and checked into DrillPlans.

Each drill is fault specs plus the reactions expected and their bounds; a malformed
drill is one UserError naming it. stack/drills/run.py runs the plans.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from safety import events as ev
from safety.drill import Drill, Reaction
from stack import config
from stack.errors import UserError
from stack.faults.grammar import Fault, parse_faults

NAME = re.compile(r"[a-z][a-z0-9_]*$")
KINDS = frozenset(v for k, v in vars(ev).items() if k.isupper() and isinstance(v, str))


# -- the catalog as written in configs/drills.yaml ---------------------------------------
@dataclass
class ReactionSpec:
    kind: str
    within_ms: float
    not_before_ms: float = 0.0
    detail: str = ""
    after: str = ""  # time it from the first event of this kind
    fault: int = 0  # which of the drill's faults it answers (0 = the first)
    since: Literal["start", "end"] = "start"  # of that fault


@dataclass
class DrillSpec:
    faults: list[str]
    about: str = ""
    expect: list[ReactionSpec] = field(default_factory=list)
    forbid: list[str] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    outcome: Literal["continues", "aborts"] = "continues"
    robot: str | None = None  # None: the catalog's default
    task: str | None = None
    policy: str | None = None
    seed: int | None = None
    duration_s: float | None = None
    set: list[str] = field(default_factory=list)  # added to the defaults' overrides


@dataclass
class Defaults:
    robot: str = "aloha_twin"
    task: str = "pick_vegetables"
    policy: str = "scripted"
    seed: int = 0
    duration_s: float = 4.0
    set: list[str] = field(default_factory=list)


@dataclass
class CatalogFile:
    drills: dict[str, DrillSpec]
    defaults: Defaults = field(default_factory=Defaults)


# -- what a drill runs with ----------------------------------------------------------------
@dataclass(frozen=True)
class DrillPlan:
    drill: Drill
    robot: str
    task: str
    policy: str
    seed: int
    duration_s: float
    overrides: tuple[str, ...]

    @property
    def name(self) -> str:
        return self.drill.name

    @property
    def fault_text(self) -> str:
        return " + ".join(self.drill.faults)


def catalog_path() -> Path:
    return config.configs_dir() / "drills.yaml"


def load_catalog(path: Path | None = None) -> dict[str, DrillPlan]:
    """Every drill of the catalog, checked: a malformed one is one UserError naming it."""
    path = path or catalog_path()
    raw = config.load_yaml(path)
    cat = config.from_dict(CatalogFile, raw, str(path))
    if not cat.drills:
        raise UserError(f"{path}: 'drills' is empty: add at least one drill")
    return {name: _plan(path, name, spec, cat.defaults) for name, spec in cat.drills.items()}


def _plan(path: Path, name: str, spec: DrillSpec, d: Defaults) -> DrillPlan:
    where = f"{path}: drill '{name}'"
    if not isinstance(name, str) or not NAME.match(name):
        raise UserError(f"{where}: a name is lower-case letters, digits and '_'; rename it")
    if not spec.faults:
        raise UserError(f"{where} has no faults: give at least one fault spec")
    try:
        faults = parse_faults(spec.faults)
    except UserError as e:
        raise UserError(f"{where}: {e}") from None
    duration = spec.duration_s if spec.duration_s is not None else d.duration_s
    if not (math.isfinite(duration) and duration > 0):
        raise UserError(f"{where}: duration_s must be a positive number of seconds")
    for kind in [*spec.forbid, *spec.counts, *(r.kind for r in spec.expect),
                 *(r.after for r in spec.expect if r.after)]:
        if kind not in KINDS:
            raise UserError(f"{where}: unknown event kind '{kind}'; known kinds: "
                            f"{', '.join(sorted(KINDS))}")
    if not (spec.expect or spec.forbid or spec.counts or spec.summary):
        raise UserError(f"{where} expects nothing: add 'expect', 'forbid' or 'counts'")
    reactions = tuple(_reaction(where, r, faults) for r in spec.expect)
    start = min(f.start for f in faults)
    _check_duration(where, reactions, start, duration)
    for k, n in spec.counts.items():
        if n < 0:
            raise UserError(f"{where}: counts.{k} must be >= 0")
    drill = Drill(
        name=name,
        faults=tuple(f.spec for f in faults),
        fault_start=start,
        expect=reactions,
        forbid=tuple(spec.forbid),
        counts=tuple(spec.counts.items()),
        summary=tuple(spec.summary.items()),
        outcome=spec.outcome,
        about=spec.about,
    )
    seed = spec.seed if spec.seed is not None else d.seed
    if not 0 <= seed < 2**31:
        raise UserError(f"{where}: seed must be in [0, 2^31), got {seed}")
    return DrillPlan(drill, spec.robot or d.robot, spec.task or d.task, spec.policy or d.policy,
                     seed, duration, (*d.set, *spec.set))


def _reaction(where: str, r: ReactionSpec, faults: list[Fault]) -> Reaction:
    what = f"{where}: reaction {r.kind}"
    if not 0 <= r.fault < len(faults):
        raise UserError(f"{what}: fault {r.fault} does not exist (0..{len(faults) - 1})")
    f = faults[r.fault]
    if r.since == "end" and math.isinf(f.end):
        raise UserError(f"{what} is timed from the end of '{f.spec}', which never ends: "
                        f"give it a window @START-END")
    if r.after and r.since == "end":
        raise UserError(f"{what}: use either 'after' or 'since: end', not both")
    if not (r.within_ms > 0 and 0 <= r.not_before_ms < r.within_ms):
        raise UserError(f"{what}: need 0 <= not_before_ms < within_ms and within_ms > 0")
    since_t = f.end if r.since == "end" else (f.start if r.fault else None)
    return Reaction(r.kind, r.within_ms / 1000, r.detail, r.after, r.not_before_ms / 1000,
                    since_t)


def _check_duration(where: str, reactions: tuple[Reaction, ...], start: float,
                    duration: float) -> None:
    """The episode must last past the latest moment each expected reaction may come."""
    latest: dict[str, float] = {}
    for r in reactions:
        base = start if r.since_t is None else r.since_t
        if r.after:
            if r.after not in latest:
                continue  # timed from an event not bounded here
            base = latest[r.after]
        latest.setdefault(r.kind, base + r.within_s)
        if base + r.within_s >= duration:
            raise UserError(f"{where}: {r.kind} may come up to {base + r.within_s:g} s, but "
                            f"the episode lasts {duration:g} s: raise duration_s")


def select(catalog: dict[str, DrillPlan], names: list[str], all_: bool) -> list[DrillPlan]:
    if names and all_:
        raise UserError("name drills or pass --all, not both")
    if not names and not all_:
        raise UserError(f"name one or more drills or pass --all; the catalog: "
                        f"{', '.join(catalog)}")
    unknown = [n for n in names if n not in catalog]
    if unknown:
        raise UserError(f"unknown drill '{unknown[0]}': choose from {', '.join(catalog)} "
                        f"(or --all)")
    return list(catalog.values()) if all_ else [catalog[n] for n in dict.fromkeys(names)]


def overrides(plan: DrillPlan) -> list[str]:
    return [*plan.overrides, f"task.episode_s={plan.duration_s}"]
