"""`stack eval`: many seeded episodes, success rate and mean score with 95% intervals.

Episodes run in parallel over processes; each is seeded on its own, so the result does
not depend on which worker ran what.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from functools import partial
from pathlib import Path
from typing import Any

from stack.commands.common import new_dir, output_folder
from stack.commands.run import episode_dir
from stack.eval.stats import mean_interval, wilson_interval
from stack.eval.workers import run_seeds
from stack.runtime.progress import bar
from stack.runtime.summary import write_json_atomic
from stack.setup import assemble


def eval_episode(root: str | None, ctx: assemble.RunContext, seed: int) -> dict[str, Any]:
    """One evaluation episode; with `root`, its recording and summary are kept too."""
    path = episode_dir(Path(root), ctx.task_name, seed) if root else None
    summary = assemble.run_one(ctx, seed, path, record=path is not None, progress_desc=None)
    if path is not None:
        write_json_atomic(path / "summary.json", summary)
    return summary


def eval_command(args: argparse.Namespace) -> int:
    kwargs = dict(
        robot=args.robot,
        task=args.task,
        policy=args.policy,
        faults=args.fault,
        overrides=args.overrides,
        depth=args.depth == "on",
        realtime=args.realtime,
        transport=args.transport,
        publish=getattr(args, "publish", False),
    )
    ctx = assemble.prepare(**kwargs)  # validates everything before any work starts
    with output_folder(Path(args.out)) as root:
        return _evaluate(ctx, kwargs, root, args)


def _evaluate(ctx: assemble.RunContext, kwargs: dict[str, Any], root: Path,
              args: argparse.Namespace) -> int:
    seeds = [args.seed + i for i in range(args.episodes)]
    workers = min(args.workers or os.cpu_count() or 1, len(seeds))
    fn = partial(eval_episode, str(root) if args.record else None)

    t0 = time.monotonic()
    results: dict[int, dict[str, Any]] = {}
    progress = bar(len(seeds), f"eval {ctx.task_name} ({ctx.policy_label})", "episode")
    for seed, summary in run_seeds(ctx, kwargs, seeds, fn, workers):
        results[seed] = summary
        progress.update(1)
        progress.set_postfix_str(_running(results))
    progress.close()

    report = summarize(ctx, [results[s] for s in seeds], args, time.monotonic() - t0)
    eval_dir = new_dir(root, f"eval_{{stamp}}_{ctx.task_name}")
    write_json_atomic(eval_dir / "eval.json", report)
    if args.json:
        print(json.dumps(report))
    else:
        print_report(report, eval_dir / "eval.json")
    return 0


def _running(results: dict[int, dict[str, Any]]) -> str:
    ok = sum(r["success"] for r in results.values())
    return f"success {ok}/{len(results)}"


def summarize(
    ctx: assemble.RunContext,
    episodes: list[dict[str, Any]],
    args: argparse.Namespace,
    wall_s: float,
) -> dict[str, Any]:
    n = len(episodes)
    ok = sum(bool(e["success"]) for e in episodes)
    scores = [float(e["score"]) for e in episodes]
    return {
        "task": ctx.task_name,
        "robot": args.robot,
        "policy": ctx.policy_label,
        "policy_note": ctx.policy_note,
        "depth": args.depth,
        "faults": list(args.fault),
        "overrides": list(args.overrides),
        "episodes": n,
        "seeds": [episodes[0]["seed"], episodes[-1]["seed"]] if episodes else [],
        "success_rate": ok / n if n else 0.0,
        "mean_score": sum(scores) / n if n else 0.0,
        "ci95": list(wilson_interval(ok, n)),
        "score_ci95": list(mean_interval(scores)),
        "limit_violations": sum(e["limit_violations"] for e in episodes),
        "wall_time_s": round(wall_s, 2),
        "per_episode": [
            {
                "seed": e["seed"],
                "success": e["success"],
                "score": e["score"],
                "subgoals": e["subgoals"],
                "measures": e["measures"],
                "steps": e["steps"],
                "safety_events": len(e["safety_events"]),
                "limit_violations": e["limit_violations"],
                "command_digest": e["command_digest"],  # equals `stack run --seed` of it
            }
            for e in episodes
        ],
    }


def print_report(r: dict[str, Any], path: Path) -> None:
    lo, hi = r["ci95"]
    slo, shi = r["score_ci95"]
    print(
        f"{r['task']} | policy {r['policy']} | depth {r['depth']} | {r['episodes']} episodes "
        f"(seeds {r['seeds'][0]}..{r['seeds'][1]})"
    )
    print(f"  success rate {r['success_rate']:.0%}  (95% CI {lo:.0%}-{hi:.0%})")
    print(f"  mean score   {r['mean_score']:.1f}  (95% CI {slo:.1f}-{shi:.1f})")
    print(f"  limit violations {r['limit_violations']}   wall time {r['wall_time_s']:.0f} s")
    print(f"  report: {path}")
