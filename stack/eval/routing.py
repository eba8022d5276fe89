"""Expert usage from episode recordings, as the paper's router analysis counts it.

U_e = N_e / sum_j N_j, where N_e counts the selected action-token dispatches routed to
expert e, aggregated over CoRE layers, Euler (denoising) steps, flow draws, chunks and
episodes (paper, Appendix "Router analysis"). The dispatches come from each recording's
`/policy/routing/trace` (docs/routing.md); they are grouped by task (its prompt), by the
subgoal being worked on when the chunk was used, and by the chunk's z_mod.

The subgoal of a chunk is the first subgoal of the task's rubric (the order of
`summary.json`'s `subgoals`) not yet done at the step the chunk arrived; once all are done,
"all done". The scorer latches subgoals, so the phases follow the rubric.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stack.errors import UserError
from stack.recorder import entities as E
from stack.recorder.readback import Recording

ALL_DONE = "all done"


@dataclass
class EpisodeRouting:
    """One recorded episode's routing: per chunk its step, z_mod and dispatch counts."""

    path: Path
    task: str
    prompt: str
    n_general: int
    n_modality: int
    layers: list[int]
    steps: list[int]  # the step each chunk arrived at
    z_mod: list[int]
    counts: np.ndarray  # [chunk, layer, expert] dispatches over Euler steps and draws
    subgoals: list[str] = field(default_factory=list)  # rubric order
    done_at: dict[str, int] = field(default_factory=dict)  # subgoal -> first step done

    def phase(self, step: int) -> str:
        for name in self.subgoals:
            if self.done_at.get(name, step + 1) > step:
                return name
        return ALL_DONE


def episode_dirs(paths: list[str]) -> list[Path]:
    """Episode folders (holding episode.rrd and summary.json) under the paths given."""
    found: list[Path] = []
    for text in paths:
        p = Path(text)
        if not p.exists():
            raise UserError(f"{p} does not exist: pass run folders or episode folders")
        if p.is_file():
            p = p.parent
        eps = [p] if (p / "episode.rrd").is_file() else sorted(
            d.parent for d in p.rglob("episode.rrd"))
        if not eps:
            raise UserError(f"{p} holds no episode.rrd: pass the --out folder of `stack run` "
                            "or `stack eval --record`")
        found += [e for e in eps if e not in found]
    return found


def read_episode(folder: Path) -> EpisodeRouting | None:
    """The routing of one episode; None if it was recorded without a routing trace."""
    summary = _summary(folder)
    rec = Recording(folder / "episode.rrd")
    rows = rec.column(E.TRACE_EXPERTS, "Tensor:data")
    if not rows:
        return None
    steps = rec.steps(E.TRACE_EXPERTS, "Tensor:data")
    z = [int(v[0]) for v in rec.column(E.TRACE_Z_MOD, "Scalars:scalars")]
    split = _tensor(rec.column(E.TRACE_SPLIT, "Tensor:data", index=None)[0][0])
    layers = _tensor(rec.column(E.TRACE_LAYERS, "Tensor:data", index=None)[0][0])
    n_exp = int(split[0] + split[1])
    counts = np.zeros((len(rows), len(layers), n_exp), np.int64)
    for c, row in enumerate(rows):
        e = _tensor(row[0]).astype(np.int64)  # [layer, step, draw, slot]
        for i in range(e.shape[0]):
            counts[c, i] = np.bincount(e[i].reshape(-1), minlength=n_exp)[:n_exp]
    names = list(summary.get("subgoals") or {})
    done_at = {}
    for name in names:
        states = rec.column(E.subgoal(name), "StateChange:state")
        at = rec.steps(E.subgoal(name), "StateChange:state")
        first = [s for s, v in zip(at, states, strict=True) if v == ["done"]]
        if first:
            done_at[name] = first[0]
    return EpisodeRouting(folder, str(summary.get("task")), _prompt(rec), int(split[0]),
                          int(split[1]), [int(x) for x in layers], steps, z, counts, names,
                          done_at)


def usage(episodes: list[EpisodeRouting]) -> dict[str, Any]:
    """U_e overall and per task, subgoal and z_mod (each with its dispatch count)."""
    kinds = {(e.n_general, e.n_modality) for e in episodes}
    if len(kinds) != 1:
        raise UserError("the recordings come from policies with different experts "
                        f"({sorted(kinds)} general/modality): draw each policy on its own")
    n_general, n_modality = kinds.pop()
    tasks = sorted({e.task for e in episodes})
    groups: dict[str, dict[str, np.ndarray]] = {"task": {}, "subgoal": {}, "z_mod": {}}
    for e in episodes:
        task = f"{e.task}: {e.prompt}" if e.prompt else e.task
        for c, step in enumerate(e.steps):
            n = e.counts[c].sum(axis=0)  # over CoRE layers
            sub = e.phase(step) if len(tasks) == 1 else f"{e.task}: {e.phase(step)}"
            for kind, key in (("task", task), ("subgoal", sub),
                              ("z_mod", f"z_mod = {e.z_mod[c]}")):
                groups[kind][key] = groups[kind].get(key, 0) + n
    order = {kind: _ordered(kind, g, episodes) for kind, g in groups.items()}
    total = sum(e.counts.sum(axis=(0, 1)) for e in episodes)
    return {
        "n_general": n_general, "n_modality": n_modality,
        "episodes": len(episodes), "chunks": sum(len(e.steps) for e in episodes),
        "overall": _share(total), "dispatches": int(total.sum()),
        **{f"by_{kind}": {k: {"usage": _share(groups[kind][k]),
                              "dispatches": int(groups[kind][k].sum())} for k in order[kind]}
           for kind in groups},
    }


def _ordered(kind: str, group: dict[str, np.ndarray], episodes: list[EpisodeRouting]
             ) -> list[str]:
    if kind != "subgoal":
        return sorted(group)
    rubric: list[str] = []  # the rubric's order, as the episodes list it
    for e in episodes:
        for name in [*e.subgoals, ALL_DONE]:
            for key in (name, f"{e.task}: {name}"):
                if key in group and key not in rubric:
                    rubric.append(key)
    return rubric


def _share(n: np.ndarray) -> list[float]:
    s = float(n.sum())
    return [float(x) / s if s else 0.0 for x in n]


def _tensor(v: dict) -> np.ndarray:
    return np.asarray(v["buffer"]).reshape(v["shape"])


def _summary(folder: Path) -> dict[str, Any]:
    try:
        return json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError) as e:
        raise UserError(f"{folder}/summary.json cannot be read ({e}): the episode did not "
                        "finish; leave it out") from None


def _prompt(rec: Recording) -> str:
    """The task's prompt from the recording's episode document (its run config)."""
    docs = rec.column(E.META_CONFIG, "TextDocument:text", index=None)
    m = re.search(r"```json\n(.*)\n```", docs[0][0], re.S) if docs else None
    try:
        return str(json.loads(m.group(1))["config"]["task"]["prompt"]) if m else ""
    except (ValueError, KeyError, TypeError):
        return ""
