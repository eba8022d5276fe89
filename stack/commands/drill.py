"""`stack drill [NAME... | --all] [--json]`: the fault-drill catalog, run in the twin.

Exit status 0 only when every drill passed. The catalog is stack/drills/catalog.py,
running and judging stack/drills/run.py; this is the command around them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from stack.commands.common import check_writable, new_dir
from stack.drills.catalog import load_catalog, select
from stack.drills.run import DrillRun, check, report, run_drills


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
        check_writable(Path(out))
        out_root = new_dir(Path(out), "drills_{stamp}")
    runs = run_drills(plans, out_root, workers=workers or os.cpu_count() or 1)
    if json_out:
        print(json.dumps(report(runs)))
        sys.stdout.flush()
    else:
        print_table(runs, out_root)
    return 0 if all(r.result.passed for r in runs) else 1


def drill_command(args: argparse.Namespace) -> int:
    return drill_main(args.names, args.all_, args.json, out=args.out, workers=args.workers)
