"""`stack drill [NAME... | --all] [--json]`: the fault-drill catalog, run in the twin.

Each drill of `configs/drills.yaml` is fault specs plus the reactions expected and their
bounds. A drill runs one short episode through the same path as `stack run`
(assemble.prepare / run_one: the faults go in at the sensor layer, the policy wrapper or
the hardware link, never into the monitors) and safety.drill.judge compares the
episode's summary with what was expected. Exit status 0 only when every drill passed.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from safety import events as ev
from safety.drill import Drill, DrillResult, Reaction, expected_text, judge
from stack import config
from stack.errors import BAD_INPUT, UserError
from stack.faults import Fault, parse_faults
from stack.progress import bar
from stack.step import StepRecord, StepSubscriber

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


# -- running ---------------------------------------------------------------------------
@dataclass
class DrillRun:
    plan: DrillPlan
    result: DrillResult
    sim_s: float
    wall_s: float
    out_dir: Path | None = None
    summary: dict[str, Any] = field(default_factory=dict)  # the episode's summary.json

    def as_json(self) -> dict[str, Any]:
        measured = {**self.result.measured, "sim_s": self.sim_s, "wall_s": round(self.wall_s, 2),
                    "failures": list(self.result.failures)}
        return {"name": self.plan.name, "fault": self.plan.fault_text,
                "expected": self.result.expected, "measured": measured,
                "passed": self.result.passed}


class _StepBar(StepSubscriber):
    """Moves the drills' progress bar one step per control step."""

    def __init__(self, progress: Any) -> None:
        self.progress = progress

    def on_step(self, rec: StepRecord) -> None:
        self.progress.update(1)


def overrides(plan: DrillPlan) -> list[str]:
    return [*plan.overrides, f"task.episode_s={plan.duration_s}"]


def prepare(plan: DrillPlan) -> Any:
    """The drill's run context; every input checked before the episode starts."""
    from stack import assemble

    return assemble.prepare(robot=plan.robot, task=plan.task, policy=plan.policy,
                            faults=list(plan.drill.faults), overrides=overrides(plan),
                            depth=True, realtime=False)


def run_drill(plan: DrillPlan, out_dir: Path | None = None, progress: Any = None) -> DrillRun:
    """One drill: its episode in the twin, judged. A crash fails the drill, with its error."""
    from stack import assemble
    from stack.summary import write_json_atomic

    t0 = time.monotonic()
    ctx = prepare(plan)
    subs = [_StepBar(progress)] if progress is not None else []
    try:
        summary = assemble.run_one(ctx, plan.seed, out_dir, record=out_dir is not None,
                                   progress_desc=None, subscribers=subs)
    except BAD_INPUT:
        raise
    except Exception as e:  # a bug in the stack: this drill fails, the others still run
        traceback.print_exc(file=sys.stderr)
        crashed = DrillResult(plan.name, False, expected_text(plan.drill), {},
                              [f"the episode crashed: {type(e).__name__}: {e}"])
        return DrillRun(plan, crashed, 0.0, time.monotonic() - t0, out_dir)
    if out_dir is not None:
        write_json_atomic(out_dir / "summary.json", summary)
    return DrillRun(plan, judge(plan.drill, summary), float(summary.get("sim_time_s", 0.0)),
                    time.monotonic() - t0, out_dir, summary)


def check(plans: list[DrillPlan]) -> list[int]:
    """Every drill's run config, checked before the first one runs; its control steps."""
    from stack.run_config import load_run_config

    steps = []
    for plan in plans:
        cfg = load_run_config(plan.robot, plan.task, overrides(plan))
        steps.append(round(plan.duration_s * cfg.robot.control_hz))
    return steps


def run_drills(plans: list[DrillPlan], out_root: Path | None = None,
               show_progress: bool = True, workers: int = 1) -> list[DrillRun]:
    """Run the drills, in catalog order in the result whatever order they finished in."""
    steps = check(plans)
    workers = max(1, min(workers, len(plans)))
    outs = [out_root / p.name if out_root is not None else None for p in plans]
    if workers == 1:
        return _run_serial(plans, outs, steps, show_progress)
    return _run_parallel(plans, outs, show_progress, workers)


def _run_serial(plans: list[DrillPlan], outs: list[Path | None], steps: list[int],
                show_progress: bool) -> list[DrillRun]:
    progress = bar(sum(steps), "drills", "step", enabled=show_progress)
    runs: list[DrillRun] = []
    try:
        for i, (plan, out, n) in enumerate(zip(plans, outs, steps, strict=True)):
            progress.set_description(f"drill {i + 1}/{len(plans)} {plan.name}")
            done = progress.n
            runs.append(run_drill(plan, out, progress if show_progress else None))
            progress.update(done + n - progress.n)  # an aborted episode fills its share too
            progress.set_postfix_str(f"passed {sum(r.result.passed for r in runs)}/{len(runs)}")
    finally:
        progress.close()
    return runs


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)  # see drill_main


def _run_parallel(plans: list[DrillPlan], outs: list[Path | None], show_progress: bool,
                  workers: int) -> list[DrillRun]:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    progress = bar(len(plans), f"drills ({workers} workers)", "drill", enabled=show_progress)
    done: dict[int, DrillRun] = {}
    # spawn: MuJoCo's GL contexts and torch's threads do not survive a fork.
    try:
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"),
                                 initializer=_worker_init) as pool:
            futures = {pool.submit(run_drill, p, o): i
                       for i, (p, o) in enumerate(zip(plans, outs, strict=True))}
            for fut in as_completed(futures):
                run = done[futures[fut]] = fut.result()
                progress.update(1)
                passed = sum(r.result.passed for r in done.values())
                verdict = "pass" if run.result.passed else "FAIL"
                progress.set_postfix_str(f"{run.plan.name} {verdict}, passed {passed}/{len(done)}")
    finally:
        progress.close()
    return [done[i] for i in range(len(plans))]


# -- reporting ---------------------------------------------------------------------------
def report(runs: list[DrillRun]) -> dict[str, Any]:
    """`stack drill --json`: {"drills": [{name, fault, expected, measured, passed}]}."""
    return {"drills": [r.as_json() for r in runs]}


def _reaction_times(measured: dict[str, Any]) -> str:
    times = [f"{k.replace('_ms', '')} {'-' if v is None else f'{v:g} ms'}"
             for k, v in measured.items() if "_ms" in k]
    return ", ".join(times) or "-"


def print_table(runs: list[DrillRun], out_root: Path | None) -> None:
    width = max(len(r.plan.name) for r in runs)
    print(f"{'drill':<{width}}  {'result':<6}  {'sim s':>5}  {'wall s':>6}  measured")
    for r in runs:
        m = r.result.measured
        audit = (f"viol. {m.get('limit_violations')}, non-finite {m.get('non_finite_commands')},"
                 f" speed {m.get('max_speed_ratio')}")
        print(f"{r.plan.name:<{width}}  {'pass' if r.result.passed else 'FAIL':<6}  "
              f"{r.sim_s:>5.1f}  {r.wall_s:>6.1f}  {_reaction_times(m)}; {audit}")
        print(f"{'':<{width}}    fault: {r.plan.fault_text}")
        print(f"{'':<{width}}    expected: {r.result.expected}")
        for f in r.result.failures:
            print(f"{'':<{width}}    ! {f}")
    passed = sum(r.result.passed for r in runs)
    print(f"{passed}/{len(runs)} drills passed")
    if out_root is not None:
        print(f"recordings: {out_root}/<drill>/episode.rrd (open with `stack review`)")
    sys.stdout.flush()


def drill_main(names: list[str], all_: bool, json_out: bool, out: str | None = "runs",
               workers: int | None = None) -> int:
    """The `stack drill` command. `out`: where recordings and summaries go (None: nowhere);
    `workers`: drills run at once in their own processes (default: one per core)."""
    plans = select(load_catalog(), list(names), all_)
    check(plans)
    import torch

    # Drills run on simulated time (inference latency is simulated), so the policy's wall
    # speed does not change a result; one thread avoids torch's threads spinning against
    # the twin for the same cores (measured: 1.4-1.9 s of CPU per core_tiny episode second
    # with one thread, 8.4 s with two, on 2 busy cores).
    torch.set_num_threads(1)
    out_root = None
    if out is not None:
        from stack.commands.common import check_writable, new_dir

        check_writable(Path(out))
        out_root = new_dir(Path(out), "drills_{stamp}")
    runs = run_drills(plans, out_root, workers=workers or os.cpu_count() or 1)
    if json_out:
        print(json.dumps(report(runs)))
        sys.stdout.flush()
    else:
        print_table(runs, out_root)
    return 0 if all(r.result.passed for r in runs) else 1
