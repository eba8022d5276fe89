"""The results table as Markdown (`stack results`, docs/results.md): per task each row's
score (Student's t 95%) and success rate (Wilson 95%) at its n beside the paper's numbers;
paired comparisons on the same seeds (exact McNemar for success, the t interval of the
per-seed score difference); the modality analysis; every rollout in an appendix.

Pure: a spec and the cells' reports (eval.json documents, stack/eval/report.py) in, text
out. A cell not run yet is a dash, so the table can be written after every cell.
"""

from __future__ import annotations

from typing import Any

from stack.eval.report import key
from stack.eval.spec import MIN_ROLLOUTS, ResultsSpec, TaskEntry
from stack.eval.stats import mcnemar_exact, paired_difference

# A row with depth on and no fault that saw depth less often than this is flagged: its
# numbers are not a with-depth result.
DEPTH_SEEN = 0.9
# (task id, row id) -> that cell's report, or None while it has not started
Reports = dict[tuple[str, str], dict[str, Any] | None]


def markdown(spec: ResultsSpec, reports: Reports, *, command: str, plot: str | None) -> str:
    done = sum(len(_ran(r)) for r in reports.values() if r)
    planned = sum(r["episodes_planned"] for r in reports.values() if r)
    complete = all(r and r["complete"] for r in reports.values())
    seeds = {t.id: spec.seeds(t) for t in spec.tasks}
    lines = [
        f"# {spec.title}",
        "",
        f"Written by `{command}`"
        + ("" if complete else f" (unfinished: {done} rollouts so far; `--resume` goes on)")
        + ". Every row runs the same seeds ("
        + "; ".join(f"{t.label}: {_seed_range(seeds[t.id])}"
                    + (f" on each fabric of `{t.fabrics}`" if t.fabrics else "")
                    for t in spec.tasks)
        + f"), robot {spec.robot}. Score: mean of the rubric's 0-100 with its Student's t "
        "95% interval; SR: success rate, Wilson 95%; n: rollouts (errors apart).",
        "",
    ]
    if planned and min(_n_planned(r) for r in reports.values() if r) < MIN_ROLLOUTS:
        lines += [f"**Fewer than {MIN_ROLLOUTS} rollouts per cell: a smoke run of the "
                  "machinery, not a result.**", ""]
    lines += _legend(spec)
    for task in spec.tasks:
        lines += _task_table(spec, task, reports)
        lines += _subgoals(spec, task, reports)
        lines += _fabrics(spec, task, reports)
        lines += _comparisons(spec, task, reports)
    if spec.modality is not None:
        lines += _modality(spec, reports, plot)
    lines += ["## Appendix: every rollout", "",
              "Each cell: subgoals reached of the task's, then the score; `err`: the "
              "episode raised (its error in the cell's eval.md, beside its eval.json); "
              "`.`: not run yet. `stack run --seed S` with the row's settings reproduces one "
              "(its command digest is in eval.json).", ""]
    for task in spec.tasks:
        lines += _appendix(spec, task, reports)
    return "\n".join(lines).rstrip("\n") + "\n"


def _legend(spec: ResultsSpec) -> list[str]:
    out = ["| row | label | policy | depth | faults |", "|---|---|---|---|---|"]
    for r in spec.rows:
        policy = (r.policy if isinstance(r.policy, str)
                  else ", ".join(f"{t}: {p}" for t, p in r.policy.items()))
        depth = f"on ({r.depth_model})" if r.depth else "off"
        out.append(f"| {r.id} | {r.label} | `{policy}` | {depth} | "
                   f"{' '.join(f'`{f}`' for f in r.faults) or '-'} |")
    return [*out, ""]


def _task_table(spec: ResultsSpec, task: TaskEntry, reports: Reports) -> list[str]:
    paper = spec.paper
    head = "| row | n | score (95% CI) | SR % (95% CI) | depth % |"
    if paper:
        head += " paper score / SR |"
    out = [f"## {task.label} (`{task.task}`"
           + (f", fabrics `{task.fabrics}`" if task.fabrics else "") + ")", "",
           head, "|" + "---|" * (head.count("|") - 1)]
    unseen = []
    for row in spec.rows:
        r = reports.get((task.id, row.id))
        share = depth_share(r)
        cells = [row.label, *_rates(r), "-" if share is None else f"{100 * share:.0f}"]
        if paper:
            p = paper.rows.get(row.id, {}).get(task.id)
            cells.append(f"{p[0]:g} / {p[1]:g}" if p else "-")
        out.append("| " + " | ".join(cells) + " |")
        if row.depth and not row.faults and share is not None and share < DEPTH_SEEN:
            unseen.append(f"{row.id} ({100 * share:.0f}%)")
    out += ["", "depth %: control steps with depth available to the policy (z_mod = 1), "
            "mean over the rollouts."]
    if unseen:
        out += ["", f"**Depth on, but the policy mostly ran without it: {', '.join(unseen)}. "
                "The depth monitor turned z_mod off; `stack run --seed S` with the row's "
                "settings shows why in its safety events.**"]
    if paper:
        out += ["", f"Paper: {paper.note}"]
    return [*out, ""]


def _subgoals(spec: ResultsSpec, task: TaskEntry, reports: Reports) -> list[str]:
    """Which subgoal each row reaches, of the rollouts it ran: where a row falls short."""
    names: list[str] = []  # in the scorer's order, as a rollout lists them
    for row in spec.rows:
        r = reports.get((task.id, row.id))
        for x in _ran(r) if r else []:
            names += [n for n in x["subgoals"] if n not in names]
    if not names:
        return []
    out = ["Subgoals reached, of the rollouts that ran:", "",
           "| row | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for row in spec.rows:
        rates = (reports.get((task.id, row.id)) or {}).get("subgoal_rates", {})
        cells = [f"{rates[n]['done']}/{rates[n]['of']}" if n in rates else "-" for n in names]
        out.append(f"| {row.id} | " + " | ".join(cells) + " |")
    return [*out, ""]


def _fabrics(spec: ResultsSpec, task: TaskEntry, reports: Reports) -> list[str]:
    """Per fabric of the selection, each row's score and SR: which cloth a row misses on."""
    cells = {row.id: reports.get((task.id, row.id)) for row in spec.rows}
    names = next((r["fabrics"] for r in cells.values() if r and r.get("fabrics")), None)
    if not names:
        return []
    out = ["Per fabric (each on the same seeds), score / SR %:", "",
           "| row | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for rid, r in cells.items():
        per = (r or {}).get("per_fabric", {})
        shown = [f"{per[f]['mean_score']:.0f} / {100 * per[f]['success_rate']:.0f}"
                 if per.get(f) and per[f]["episodes"] > per[f]["errors"] else "-"
                 for f in names]
        out.append(f"| {rid} | " + " | ".join(shown) + " |")
    return [*out, ""]


def _rates(r: dict[str, Any] | None) -> list[str]:
    if not r or not _ran(r):
        return ["0", "-", "-"]
    n = len(_ran(r))
    slo, shi = r["score_ci95"]
    lo, hi = r["ci95"]
    errors = f" (+{r['errors']} errors)" if r["errors"] else ""
    return [f"{n}{errors}", f"{r['mean_score']:.1f} ({slo:.1f}-{shi:.1f})",
            f"{100 * r['success_rate']:.0f} ({100 * lo:.0f}-{100 * hi:.0f})"]


def paired(a: dict[str, Any] | None, b: dict[str, Any] | None) -> dict[str, Any] | None:
    """Row a against row b on the rollouts both ran (same fabric and seed, no error):
    the score difference a - b with its t 95% interval, each's successes, the discordant
    counts and the exact McNemar p."""
    if not a or not b:
        return None
    rows_b = {key(r): r for r in _ran(b)}
    pairs = [(r, rows_b[key(r)]) for r in _ran(a) if key(r) in rows_b]
    if not pairs:
        return None
    diff, ci = paired_difference([float(x["score"]) for x, _ in pairs],
                                 [float(y["score"]) for _, y in pairs])
    a_only = sum(bool(x["success"]) and not y["success"] for x, y in pairs)
    b_only = sum(bool(y["success"]) and not x["success"] for x, y in pairs)
    return {"pairs": len(pairs), "score_diff": diff, "score_diff_ci95": list(ci),
            "a_successes": sum(bool(x["success"]) for x, _ in pairs),
            "b_successes": sum(bool(y["success"]) for _, y in pairs),
            "a_only": a_only, "b_only": b_only, "p": mcnemar_exact(a_only, b_only)}


def _comparisons(spec: ResultsSpec, task: TaskEntry, reports: Reports) -> list[str]:
    if not spec.comparisons:
        return []
    out = ["Paired on the same seeds (a - b):", "",
           "| comparison | a | b | pairs | score a - b (95% CI) | SR a / b | a only / b only "
           "| McNemar p (exact) |", "|---|---|---|---|---|---|---|---|"]
    for c in spec.comparisons:
        p = paired(reports.get((task.id, c.a)), reports.get((task.id, c.b)))
        if p is None:
            out.append(f"| {c.name} | {c.a} | {c.b} | 0 | - | - | - | - |")
            continue
        lo, hi = p["score_diff_ci95"]
        out.append(f"| {c.name} | {c.a} | {c.b} | {p['pairs']} | {p['score_diff']:+.1f} "
                   f"({lo:+.1f} to {hi:+.1f}) | {p['a_successes']} / {p['b_successes']} | "
                   f"{p['a_only']} / {p['b_only']} | {p['p']:.3g} |")
    return [*out, ""]


def _modality(spec: ResultsSpec, reports: Reports, plot: str | None) -> list[str]:
    m = spec.modality
    assert m is not None
    out = ["## Modality analysis", "",
           "Score with depth minus score without, paired on the same seeds (95% t interval; "
           "McNemar p for success). The paper's claim: CoRE-VLA keeps its score without "
           "depth and gains with it; the naive-depth model drops without it.", "",
           "| task | model | with depth | without | with - without (95% CI) | McNemar p |",
           "|---|---|---|---|---|---|"]
    models = [("CoRE-VLA", m.core), *([("naive depth", m.naive)] if m.naive else [])]
    for task in spec.tasks:
        for name, pair in models:
            w = reports.get((task.id, pair.with_depth))
            wo = reports.get((task.id, pair.without_depth))
            p = paired(w, wo)
            delta = "-"
            if p is not None:
                lo, hi = p["score_diff_ci95"]
                delta = f"{p['score_diff']:+.1f} ({lo:+.1f} to {hi:+.1f}), {p['pairs']} pairs"
            out.append(f"| {task.label} | {name} ({pair.with_depth} vs {pair.without_depth}) "
                       f"| {_score(w)} | {_score(wo)} | {delta} | "
                       f"{'-' if p is None else format(p['p'], '.3g')} |")
    out.append("")
    if m.curve:
        out += ["Score against the share of control steps with depth available (z_mod = 1), "
                "measured per rollout:", "",
                "| row | " + " | ".join(f"{t.label} share / score" for t in spec.tasks) + " |",
                "|---|" + "---|" * len(spec.tasks)]
        for rid in m.curve:
            cells = [_share_score(reports.get((t.id, rid))) for t in spec.tasks]
            out.append(f"| {rid} | " + " | ".join(cells) + " |")
        out.append("")
        if plot:
            out += [f"![score against the share of frames with depth]({plot})", ""]
    return out


def depth_share(r: dict[str, Any] | None) -> float | None:
    """The mean share of steps with depth available over a cell's rollouts (None: none
    ran, or the report predates the measure)."""
    shares = [x.get("depth_available_fraction") for x in _ran(r)] if r else []
    if not shares or any(s is None for s in shares):
        return None
    return sum(shares) / len(shares)


def _share_score(r: dict[str, Any] | None) -> str:
    share = depth_share(r)
    if share is None:
        return "-"
    return f"{100 * share:.0f}% / {_score(r)}"


def _score(r: dict[str, Any] | None) -> str:
    if not r or not _ran(r):
        return "-"
    lo, hi = r["score_ci95"]
    return f"{r['mean_score']:.1f} ({lo:.1f}-{hi:.1f})"


def _appendix(spec: ResultsSpec, task: TaskEntry, reports: Reports) -> list[str]:
    by_row = {row.id: {key(x): x for x in (reports.get((task.id, row.id)) or {}).get(
        "per_episode", [])} for row in spec.rows}
    # by fabric in the selection's order (as each cell's report), then by seed
    mine = [reports.get((task.id, row.id)) for row in spec.rows]
    order = {f: i for r in mine if r for i, f in enumerate(r.get("fabrics") or [])}
    keys = sorted({k for rows in by_row.values() for k in rows},
                  key=lambda k: (order.get(k[0], -1), k[1]))
    fabric = task.fabrics is not None
    head = "| seed |" + (" fabric |" if fabric else "") + "".join(
        f" {row.id} |" for row in spec.rows)
    out = [f"### {task.label}", "", head, "|" + "---|" * (head.count("|") - 1)]
    for k in keys:
        cells = [_rollout(by_row[row.id].get(k)) for row in spec.rows]
        out.append(f"| {k[1]} |" + (f" {k[0]} |" if fabric else "")
                   + "".join(f" {c} |" for c in cells))
    return [*out, ""]


def _rollout(x: dict[str, Any] | None) -> str:
    if x is None:
        return "."
    if "error" in x:
        return "err"
    goals = x["subgoals"]
    return f"{sum(bool(v) for v in goals.values())}/{len(goals)}, {float(x['score']):g}"


def _ran(r: dict[str, Any]) -> list[dict[str, Any]]:
    return [x for x in r["per_episode"] if "error" not in x]


def _n_planned(r: dict[str, Any]) -> int:
    return int(r["episodes_planned"])


def _seed_range(seeds: list[int]) -> str:
    return f"{seeds[0]}..{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
