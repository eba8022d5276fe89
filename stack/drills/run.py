"""Running drills: each one short episode through the same path as `stack run`
(setup.assemble: the faults go in at the sensor layer, the policy wrapper or the
hardware link, never into the monitors), judged by safety.drill.judge against what the
catalog expects. Drills run in catalog order, serially or over the shared worker pool.
"""

from __future__ import annotations

import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from safety.drill import DrillResult, expected_text, judge
from stack.drills.catalog import DrillPlan, overrides
from stack.errors import BAD_INPUT
from stack.eval.workers import parallel_map
from stack.runtime.progress import bar
from stack.runtime.step import StepRecord, StepSubscriber
from stack.runtime.summary import write_json_atomic
from stack.setup import assemble
from stack.setup.run_config import load_run_config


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


def prepare(plan: DrillPlan) -> Any:
    """The drill's run context; every input checked before the episode starts."""
    return assemble.prepare(robot=plan.robot, task=plan.task, policy=plan.policy,
                            faults=list(plan.drill.faults), overrides=overrides(plan),
                            depth=True, realtime=False)


def run_drill(plan: DrillPlan, out_dir: Path | None = None, progress: Any = None) -> DrillRun:
    """One drill: its episode in the twin, judged. A crash fails the drill, with its error."""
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


def _run_parallel(plans: list[DrillPlan], outs: list[Path | None], show_progress: bool,
                  workers: int) -> list[DrillRun]:
    progress = bar(len(plans), f"drills ({workers} workers)", "drill", enabled=show_progress)
    done: dict[int, DrillRun] = {}
    try:
        for i, run in parallel_map(run_drill, list(zip(plans, outs, strict=True)), workers):
            done[i] = run
            progress.update(1)
            passed = sum(r.result.passed for r in done.values())
            verdict = "pass" if run.result.passed else "FAIL"
            progress.set_postfix_str(f"{run.plan.name} {verdict}, passed {passed}/{len(done)}")
    finally:
        progress.close()
    return [done[i] for i in range(len(plans))]


def report(runs: list[DrillRun]) -> dict[str, Any]:
    """`stack drill --json`: {"drills": [{name, fault, expected, measured, passed}]}."""
    return {"drills": [r.as_json() for r in runs]}
