"""An evaluation's report, `eval.json`, rewritten whole after every episode: a crash or
Ctrl-C keeps what finished, and `stack eval --resume` finds the unfinished report of the
same settings and runs only the seeds it lacks.

An episode whose run raised is an error row (`{"seed", "error", ...}`): counted in
`errors`, left out of the rates (it measured the stack, not the policy).

Every row names its `fabric` (the fold's cloth, None for other tasks). An evaluation over
several fabrics (`stack eval --fabrics`, settings `fabrics`) runs the same seeds on each and
adds `per_fabric`: each fabric's rates, as the whole report's. `eval.md` beside it is the
per-rollout table (stack/eval/table.py), rewritten with it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from stack.eval.stats import mean_interval, wilson_interval
from stack.runtime.summary import write_json_atomic

NAME = "eval.json"
MARKDOWN = "eval.md"
# What an evaluation is: a report resumes only into the same settings.
SETTINGS = ("task", "robot", "policy", "depth", "faults", "overrides", "seeds",
            "episodes_planned", "fabrics")


def error_row(seed: int, exc: BaseException, fabric: str | None = None) -> dict[str, Any]:
    return {"seed": seed, "fabric": fabric, "error": f"{type(exc).__name__}: {exc}",
            "success": False, "score": None, "subgoals": {}}


def row(summary: dict[str, Any]) -> dict[str, Any]:
    """One episode's line of the report, from its summary (or an error row as it is)."""
    if "error" in summary:
        return dict(summary)
    return {
        "seed": summary["seed"],
        "fabric": summary.get("fabric"),
        "success": summary["success"],
        "score": summary["score"],
        "subgoals": summary["subgoals"],
        "measures": summary["measures"],
        "variation": summary.get("variation", {}),
        "steps": summary["steps"],
        # share of steps with z_mod = 1 (the results' modality analysis draws score by it)
        "depth_available_fraction": summary.get("depth_available_fraction"),
        "wall_time_s": summary.get("wall_time_s"),
        "end_reason": summary.get("end_reason"),
        "safety_events": len(summary["safety_events"]),
        "limit_violations": summary["limit_violations"],
        "command_digest": summary["command_digest"],  # equals `stack run --seed` of it
        "recording": summary.get("recording"),
        "scene": summary.get("scene"),  # the twin's scene draw ({"set": "none"}: as drawn)
    }


def key(r: dict[str, Any]) -> tuple[str, int]:
    """What one rollout is: its fabric and its seed."""
    return (r.get("fabric") or "", r["seed"])


def report(settings: dict[str, Any], rows: list[dict[str, Any]], wall_s: float) -> dict:
    """The whole report over the rows finished so far (by fabric in the settings' order,
    then by seed)."""
    order = {f: i for i, f in enumerate(settings.get("fabrics") or [])}
    rows = sorted(rows, key=lambda r: (order.get(r.get("fabric"), -1), r["seed"]))
    doc = {
        **settings,
        "complete": len(rows) == settings["episodes_planned"],
        **rates(rows),
        "wall_time_s": round(wall_s, 2),
        "per_episode": rows,
    }
    if settings.get("fabrics"):
        doc["per_fabric"] = {
            f: rates([r for r in rows if r.get("fabric") == f]) for f in settings["fabrics"]
        }
    return doc


def by_fabric(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """A report over several fabrics as one report per fabric (its `fabric` set, its rows
    and rates), for the plot and the Rerun view; any other report as it is."""
    if not doc.get("fabrics"):
        return [doc]
    return [{**doc, **doc["per_fabric"][f], "fabric": f,
             "per_episode": [r for r in doc["per_episode"] if r.get("fabric") == f]}
            for f in doc["fabrics"]]


def rates(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate and mean score with their 95% intervals over `rows` (errors left out)."""
    ran = [r for r in rows if "error" not in r]
    n, ok = len(ran), sum(bool(r["success"]) for r in ran)
    scores = [float(r["score"]) for r in ran]
    return {
        "episodes": len(rows),
        "errors": len(rows) - n,
        "success_rate": ok / n if n else 0.0,
        "mean_score": sum(scores) / n if n else 0.0,
        "ci95": list(wilson_interval(ok, n)),
        "score_ci95": list(mean_interval(scores, bounds=(0.0, 100.0))),  # the rubric's range
        "subgoal_rates": subgoal_rates(ran),
        "limit_violations": sum(r["limit_violations"] for r in ran),
    }


def subgoal_rates(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per subgoal: episodes that reached it, of those that ran, with a Wilson interval."""
    names = sorted({k for r in rows for k in r["subgoals"]})
    out = {}
    for name in names:
        k = sum(bool(r["subgoals"].get(name)) for r in rows)
        out[name] = {"done": k, "of": len(rows), "ci95": list(wilson_interval(k, len(rows)))}
    return out


class EvalLog:
    """`eval.json` in `folder`, rewritten after every row; `rows` what it holds so far."""

    def __init__(self, folder: Path, settings: dict[str, Any],
                 rows: list[dict[str, Any]] | None = None, wall_before_s: float = 0.0) -> None:
        self.path, self.settings = folder / NAME, settings
        self.rows = list(rows or [])
        self.wall_before_s = wall_before_s

    def add(self, summary: dict[str, Any], wall_s: float) -> dict[str, Any]:
        self.rows.append(row(summary))
        return self.write(wall_s)

    def write(self, wall_s: float) -> dict[str, Any]:
        from stack.eval.table import write_markdown

        doc = report(self.settings, self.rows, self.wall_before_s + wall_s)
        write_json_atomic(self.path, doc)
        write_markdown(doc, self.path.with_name(MARKDOWN))
        return doc

    def done(self) -> set[tuple[str, int]]:
        """The rollouts finished: (fabric or "", seed), as `key`."""
        return {key(r) for r in self.rows}


def unfinished(root: Path, settings: dict[str, Any]) -> EvalLog | None:
    """The newest unfinished report under `root` of these settings, to resume."""
    for path in sorted(root.glob(f"eval_*/{NAME}"), key=lambda p: p.stat().st_mtime,
                       reverse=True):
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if (isinstance(doc, dict) and not doc.get("complete", True)
                and all(doc.get(k) == settings.get(k) for k in SETTINGS)):
            return EvalLog(path.parent, settings, doc.get("per_episode", []),
                           float(doc.get("wall_time_s", 0.0)))
    return None
