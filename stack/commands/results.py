"""`stack results --spec FILE --out DIR`: the results table (docs/results.md) as one
command that a person can rerun.

Every cell (a task of the spec, one of its rows) is an evaluation of `stack eval`'s kind,
its eval.json (stack/eval/report.py) in `DIR/<task id>/<row id>/`, rewritten after every
episode; every cell runs the spec's seeds, so rows pair up seed by seed. All cells are
prepared (configs, policies, faults, fabrics) before any episode runs; then the episodes of
all cells go over one pool of workers. `--resume` goes on where DIR stopped, cell by cell
and episode by episode; a cell whose settings changed since is refused. The Markdown
(stack/eval/results.py) and the modality plot (stack/eval/depth_share.py) are rewritten
whenever a cell finishes and at the end.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shlex
import sys
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from stack.commands.common import output_folder
from stack.commands.evaluate import eval_episode, fabric_variants, settings
from stack.config import to_dict
from stack.errors import UserError
from stack.eval import spec as spec_mod
from stack.eval.report import NAME, SETTINGS, EvalLog
from stack.eval.results import Reports, markdown
from stack.eval.workers import run_jobs
from stack.runtime.progress import bar
from stack.setup import assemble

SPEC_COPY = "spec.json"  # the spec a results folder was made from, as read


# A cell's settings to run: its fabric (or None) and prepare() keywords. Not the prepared
# context: a table's hundred of them, each with its policy loaded, would be gigabytes; the
# workers prepare what they run (stack/eval/workers.py run_jobs).
Setting = tuple[str | None, dict[str, Any]]
# One cell before its log opens: its task, row, settings and eval.json settings
Planned = tuple[spec_mod.TaskEntry, spec_mod.Row, list[Setting], dict[str, Any]]


@dataclass
class Cell:
    task: spec_mod.TaskEntry
    row: spec_mod.Row
    variants: list[Setting]
    log: EvalLog
    seeds: list[int]
    report: dict[str, Any] | None = None  # the newest eval.json it wrote
    started: float | None = None  # monotonic time its first episode of this run began

    @property
    def name(self) -> str:
        return f"{self.task.id}/{self.row.id}"

    def missing(self) -> list[tuple[dict[str, Any], int]]:
        """The (prepare() keywords, seed) of the rollouts this cell still lacks."""
        done = self.log.done()
        return [(kw, s) for fabric, kw in self.variants for s in self.seeds
                if (fabric or "", s) not in done]

    def add(self, summary: dict[str, Any]) -> None:
        now = time.monotonic()
        if self.started is None:  # its own time, not the whole table's
            self.started = now - float(summary.get("wall_time_s") or 0.0)
        self.report = self.log.add(summary, now - self.started)


def results_command(args: argparse.Namespace) -> int:
    spec = spec_mod.load(Path(args.spec))
    planned = _prepare(spec, args.spec)  # everything checked before any work starts
    with output_folder(Path(args.out)) as root:
        cells = _open(planned, root, spec, args.resume)
        return _run(spec, cells, root, args)


def _prepare(spec: spec_mod.ResultsSpec, where: str) -> list[Planned]:
    out = []
    for task in spec.tasks:
        for row in spec.rows:
            kwargs = dict(robot=spec.robot, task=task.task, policy=row.policy_for(task.id),
                          faults=list(row.faults),
                          overrides=[*spec.overrides, *task.overrides, *row.set_overrides()],
                          depth=row.depth, realtime=False, transport="default", publish=False)
            try:
                ctx = assemble.prepare(**kwargs)
                variants = fabric_variants(ctx, kwargs, task.fabrics)
            except UserError as e:
                raise UserError(f"{where}: cell {task.id}/{row.id}: {e}") from None
            n = spec.episodes_of(task) * len(variants)
            if n < spec.min_rollouts:
                raise UserError(
                    f"{where}: cell {task.id}/{row.id} has {n} rollouts, fewer than "
                    f"min_rollouts {spec.min_rollouts}: raise episodes (per fabric, with "
                    "fabrics)")
            cell_settings = settings(ctx, variants, kwargs, spec.seed, spec.episodes_of(task),
                                     task.fabrics is not None)
            cell_settings["policy_digest"] = _digest(ctx)
            out.append((task, row, [(name, kw) for name, _, kw in variants], cell_settings))
    return out


def _digest(ctx: assemble.RunContext) -> str | None:
    """The checkpoint's files, hashed: a checkpoint retrained at the same path is another
    row, which --resume must not mix into the old one's rollouts."""
    if ctx.choice.kind != "checkpoint":
        return None  # a config name is its seeded init; scripted is the expert
    path = Path(ctx.choice.spec)
    files = sorted(p for p in path.iterdir() if p.is_file()) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _open(planned: list[Planned], root: Path, spec: spec_mod.ResultsSpec,
          resume: bool) -> list[Cell]:
    """Each cell's log: new, or with --resume the rows its eval.json holds."""
    copy = root / SPEC_COPY
    if not resume and (copy.exists() or any(root.glob(f"*/*/{NAME}"))):
        raise UserError(f"{root} already holds a results run: --resume goes on with it, or "
                        "give another --out")
    if resume and not copy.exists():
        raise UserError(f"--resume: {root} holds no results run ({SPEC_COPY} missing): run "
                        "without --resume")
    cells = []
    for task, row, variants, cell_settings in planned:
        folder = root / task.id / row.id
        rows, wall = [], 0.0
        path = folder / NAME
        if path.exists():
            try:
                doc = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                raise UserError(f"--resume: {path} cannot be read: delete that cell's folder "
                                "to run it again") from None
            changed = [k for k in (*SETTINGS, "policy_digest")
                       if doc.get(k) != cell_settings.get(k)]
            if changed:
                raise UserError(f"--resume: cell {task.id}/{row.id} in {root} ran with other "
                                f"settings ({', '.join(changed)}): give another --out, or "
                                "delete that cell's folder to run it anew")
            rows, wall = doc.get("per_episode", []), float(doc.get("wall_time_s", 0.0))
        folder.mkdir(parents=True, exist_ok=True)
        cell = Cell(task, row, variants, EvalLog(folder, cell_settings, rows, wall),
                    spec.seeds(task))
        cell.report = cell.log.write(0.0)
        cells.append(cell)
    copy.write_text(json.dumps(to_dict(spec), indent=1), encoding="utf-8")
    return cells


def _run(spec: spec_mod.ResultsSpec, cells: list[Cell], root: Path,
         args: argparse.Namespace) -> int:
    jobs = [(i, kw, s) for i, c in enumerate(cells) for kw, s in c.missing()]
    planned = sum(c.log.settings["episodes_planned"] for c in cells)
    table = Path(args.markdown) if args.markdown else root / "results.md"
    left = {i: len(c.missing()) for i, c in enumerate(cells)}
    progress = bar(planned, "results", "rollout")
    progress.update(planned - len(jobs))
    fn = partial(eval_episode, None, "results")
    try:
        for j, summary in run_jobs([(kw, s) for _, kw, s in jobs], fn,
                                         args.workers or os.cpu_count() or 1):
            i = jobs[j][0]
            cells[i].add(summary)
            progress.update(1)
            progress.set_postfix_str(cells[i].name)
            left[i] -= 1
            if left[i] == 0:  # a cell done: the table as far as it goes
                _write(spec, cells, table, args)
    except KeyboardInterrupt:
        progress.close()
        _write(spec, cells, table, args)
        kept = sum(len(c.log.rows) for c in cells)
        print(f"{root}: {kept} of {planned} rollouts kept; the same command with --resume "
              "runs the rest", file=sys.stderr)
        raise
    progress.close()
    _write(spec, cells, table, args)
    _print(spec, cells, table)
    return 0


def _write(spec: spec_mod.ResultsSpec, cells: list[Cell], path: Path,
           args: argparse.Namespace) -> None:
    """results.md and its plot beside it. The plot only shows the table: a failure to
    draw it is said, and the table is written."""
    reports: Reports = {(c.task.id, c.row.id): c.report for c in cells}
    plot_name = None
    if spec.modality is not None and spec.modality.curve:
        from stack.eval.depth_share import plot

        png = path.with_name(f"{path.stem}_depth_share.png")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            if plot(spec, reports, png) is not None:
                plot_name = png.name
        except Exception as e:
            print(f"stack results: {png} not written ({type(e).__name__}: {e})",
                  file=sys.stderr)
    text = markdown(spec, reports, command=_command(args), plot=plot_name)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)  # a reader never sees half a table


def _command(args: argparse.Namespace) -> str:
    parts = ["stack", "results", "--spec", args.spec, "--out", args.out]
    if args.markdown:
        parts += ["--markdown", args.markdown]
    return shlex.join(parts)


def _print(spec: spec_mod.ResultsSpec, cells: list[Cell], path: Path) -> None:
    for task in spec.tasks:
        print(f"{task.label} ({task.task})")
        for c in (c for c in cells if c.task.id == task.id):
            r = c.report
            assert r is not None
            lo, hi = r["ci95"]
            slo, shi = r["score_ci95"]
            errors = f", {r['errors']} errors" if r["errors"] else ""
            print(f"  {c.row.id:<20} n {r['episodes'] - r['errors']:>3}{errors}  score "
                  f"{r['mean_score']:5.1f} ({slo:5.1f}-{shi:5.1f})  SR "
                  f"{r['success_rate']:4.0%} ({lo:4.0%}-{hi:4.0%})")
    print(f"table: {path}")
