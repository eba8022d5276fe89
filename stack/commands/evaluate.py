"""`stack eval`: many seeded episodes, success rate and mean score with 95% intervals.

Episodes run in parallel over processes; each is seeded on its own, so the result does
not depend on which worker ran what. eval.json (stack/eval/report.py), eval.png and
eval.rrd are rewritten after every episode: Ctrl-C or a crash keeps what finished, and
`--resume` runs the seeds the unfinished report of the same settings lacks.

`--fabrics all|eval|NAME,NAME` (fold) runs the same seeds on each fabric of the catalog
(configs/fabrics.yaml) and reports each; eval.md beside eval.json is the per-rollout table,
which `--table` prints too.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

from stack.commands.common import new_dir, output_folder, scene_overrides
from stack.commands.run import episode_dir
from stack.errors import BAD_INPUT, UserError
from stack.eval.report import EvalLog, by_fabric, error_row, unfinished
from stack.eval.table import markdown
from stack.eval.workers import run_seeds
from stack.runtime.progress import bar
from stack.runtime.summary import write_json_atomic
from stack.setup import assemble


def eval_episode(root: str | None, name: str, ctx: assemble.RunContext,
                 seed: int) -> dict[str, Any]:
    """One evaluation episode; with `root`, its recording and summary are kept too, in a
    folder named `name` and the seed. Its run raising is its error row
    (stack/eval/report.py), not the end of the evaluation."""
    path = episode_dir(Path(root), name, seed) if root else None
    try:
        summary = assemble.run_one(ctx, seed, path, record=path is not None, progress_desc=None)
    except BAD_INPUT:
        raise  # bad input stops the evaluation with its one line
    except Exception as e:
        return error_row(seed, e, ctx.cfg.task.fabric)
    if path is not None:
        write_json_atomic(path / "summary.json", summary)
    return summary


def eval_command(args: argparse.Namespace) -> int:
    kwargs = dict(
        robot=args.robot,
        task=args.task,
        policy=args.policy,
        faults=args.fault,
        overrides=scene_overrides(args),
        depth=args.depth == "on",
        realtime=args.realtime,
        transport=args.transport,
        publish=getattr(args, "publish", False),
    )
    if args.json and args.table:
        raise UserError("--json prints one JSON object and nothing else: give --json or "
                        "--table (eval.md beside eval.json has the table either way)")
    ctx = assemble.prepare(**kwargs)  # validates everything before any work starts
    variants = fabric_variants(ctx, kwargs, args.fabrics)
    with output_folder(Path(args.out)) as root:
        return _evaluate(ctx, variants, root, args)


# One evaluated setting: its name (the fabric, or None), run context and prepare() keywords
Variant = tuple[str | None, assemble.RunContext, dict[str, Any]]


def fabric_variants(ctx: assemble.RunContext, kwargs: dict[str, Any],
                    selection: str | None) -> list[Variant]:
    """The settings the seeds run on: one, or with a fabric selection (--fabrics) one per
    fabric (each prepared and so checked before any episode runs)."""
    if selection is None:
        return [(ctx.cfg.task.fabric, ctx, kwargs)]
    from stack.setup import fabrics

    if ctx.task_name != fabrics.TASK:
        raise UserError(f"--fabrics: task {ctx.task_name} has no cloth; fabrics are the "
                        f"{fabrics.TASK} task's (leave --fabrics out)")
    if any(o.startswith("task.fabric=") for o in kwargs["overrides"]):
        raise UserError("--fabrics and --set task.fabric both choose the cloth: give one")
    out = []
    for name in fabrics.select(selection):
        kw = dict(kwargs, overrides=[*kwargs["overrides"], f"task.fabric={name}"])
        out.append((name, assemble.prepare(**kw), kw))
    return out


def settings(ctx: assemble.RunContext, variants: list[Variant], kwargs: dict[str, Any],
             seed: int, episodes: int, by_fabric: bool) -> dict[str, Any]:
    """What an evaluation is (eval.json's settings; --resume goes on only with the same):
    `kwargs` its prepare() keywords, `by_fabric` whether it ran a fabric selection."""
    fabrics = [name for name, _, _ in variants] if by_fabric else None
    return {"task": ctx.task_name, "robot": kwargs["robot"], "policy": ctx.policy_label,
            "policy_note": ctx.policy_note, "depth": "on" if kwargs["depth"] else "off",
            "faults": list(kwargs["faults"]), "overrides": list(kwargs["overrides"]),
            "seeds": [seed, seed + episodes - 1],
            "episodes_planned": episodes * len(variants), "fabrics": fabrics}


def _open_log(ctx: assemble.RunContext, variants: list[Variant], root: Path,
              args: argparse.Namespace) -> EvalLog:
    base = {**variants[0][2], "overrides": scene_overrides(args)}  # without the fabric
    settings_ = settings(ctx, variants, base, args.seed, args.episodes,
                         args.fabrics is not None)
    if not args.resume:
        return EvalLog(new_dir(root, f"eval_{{stamp}}_{ctx.task_name}"), settings_)
    log = unfinished(root, settings_)
    if log is None:
        raise UserError(f"--resume: {root} holds no unfinished evaluation of these settings "
                        "(task, robot, policy, depth, faults, --set, seeds, fabrics): run "
                        "without --resume")
    return log


def _evaluate(ctx: assemble.RunContext, variants: list[Variant], root: Path,
              args: argparse.Namespace) -> int:
    log = _open_log(ctx, variants, root, args)
    done = log.done()
    t0 = time.monotonic()
    report = log.write(0.0)  # there from the start, rewritten after every episode
    planned = report["episodes_planned"]
    progress = bar(planned, f"eval {ctx.task_name} ({ctx.policy_label})", "episode")
    progress.update(report["episodes"])
    try:
        for name, vctx, vkwargs in variants:
            seeds = [args.seed + i for i in range(args.episodes)
                     if (name or "", args.seed + i) not in done]
            if not seeds:
                continue
            workers = min(args.workers or os.cpu_count() or 1, len(seeds))
            folder = f"{ctx.task_name}_{name}" if args.fabrics is not None else ctx.task_name
            fn = partial(eval_episode, str(root) if args.record else None, folder)
            for _seed, summary in run_seeds(vctx, vkwargs, seeds, fn, workers):
                report = log.add(summary, time.monotonic() - t0)
                _pictures(report, log.path.parent)
                progress.update(1)
                progress.set_postfix_str(_running(report))
    except KeyboardInterrupt:
        progress.close()
        print(f"{log.path}: {len(log.rows)} of {planned} episodes kept; the same "
              "command with --resume runs the rest", file=sys.stderr)
        raise
    progress.close()
    report = log.write(time.monotonic() - t0)
    _pictures(report, log.path.parent)
    if args.json:
        print(json.dumps(report))
    else:
        print_report(report, log.path)
    if args.table:
        print()
        print(markdown(report), end="")
    return 0


def _pictures(report: dict[str, Any], folder: Path) -> None:
    """eval.png and eval.rrd beside eval.json, as up to date as it is. They only show
    the report: a failure to draw them is said, and the evaluation goes on."""
    from stack.eval.plot import plot
    from stack.eval.rrd import write_rrd

    for name, draw in (("eval.png", plot), ("eval.rrd", write_rrd)):
        try:
            draw(by_fabric(report), folder / name)
        except Exception as e:
            print(f"stack eval: {folder / name} not written ({type(e).__name__}: {e}); "
                  "eval.json has every row", file=sys.stderr)


def _running(report: dict[str, Any]) -> str:
    ok = sum(bool(r["success"]) for r in report["per_episode"])
    errors = f", {report['errors']} errors" if report["errors"] else ""
    return f"success {ok}/{report['episodes']}{errors}"


def print_report(r: dict[str, Any], path: Path) -> None:
    lo, hi = r["ci95"]
    slo, shi = r["score_ci95"]
    print(
        f"{r['task']} | policy {r['policy']} | depth {r['depth']} | {r['episodes']} episodes "
        f"(seeds {r['seeds'][0]}..{r['seeds'][1]}"
        + (f" on each of {len(r['fabrics'])} fabrics)" if r.get("fabrics") else ")")
    )
    print(f"  success rate {r['success_rate']:.0%}  (95% CI {lo:.0%}-{hi:.0%})")
    print(f"  mean score   {r['mean_score']:.1f}  (95% CI {slo:.1f}-{shi:.1f}, Student's t)")
    for name, g in r["subgoal_rates"].items():
        glo, ghi = g["ci95"]
        print(f"  {name:<16} {g['done']}/{g['of']}  (95% CI {glo:.0%}-{ghi:.0%})")
    if r.get("per_fabric"):
        print_fabrics(r["per_fabric"])
    if r["errors"]:
        print(f"  ERRORS           {r['errors']} episodes raised (their rows in the report, "
              "left out of the rates)")
    print(f"  limit violations {r['limit_violations']}   wall time {r['wall_time_s']:.0f} s")
    print(f"  report: {path} (per-rollout table eval.md, plot eval.png, Rerun eval.rrd "
          "beside it)")


def print_fabrics(per_fabric: dict[str, dict[str, Any]]) -> None:
    """One row per fabric: n, success rate (Wilson) and mean score (Student's t), 95%."""
    width = max(len("fabric"), *map(len, per_fabric))
    print(f"  {'fabric':<{width}}  {'n':>3}  success (95% CI)     mean score (95% CI)")
    for name, f in per_fabric.items():
        lo, hi = f["ci95"]
        slo, shi = f["score_ci95"]
        errors = f"  ({f['errors']} errors)" if f["errors"] else ""
        print(f"  {name:<{width}}  {f['episodes']:>3}  {f['success_rate']:>4.0%} "
              f"({lo:>4.0%}-{hi:>4.0%})   {f['mean_score']:5.1f} ({slo:5.1f}-{shi:5.1f}){errors}")
