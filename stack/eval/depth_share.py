"""The modality analysis' plot: per task, each curve row's mean score (Student's t 95%)
against its measured share of control steps with depth available (z_mod = 1), so rows
that lose depth at different times T lie between "never" and "always"."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display, no GUI toolkit
import matplotlib.pyplot as plt  # noqa: E402

from stack.eval.results import Reports, depth_share  # noqa: E402
from stack.eval.spec import ResultsSpec  # noqa: E402


def plot(spec: ResultsSpec, reports: Reports, path: Path) -> Path | None:
    """Write the PNG at `path`; None (nothing written) when no curve row has run yet."""
    assert spec.modality is not None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    drawn, named = False, set()
    for i, task in enumerate(spec.tasks):
        points = []
        for rid in spec.modality.curve:
            r = reports.get((task.id, rid))
            share = depth_share(r)
            if r is None or share is None:
                continue
            lo, hi = r["score_ci95"]
            points.append((100 * share, r["mean_score"], lo, hi, rid))
        if not points:
            continue
        points.sort()
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        err = [[y - p[2] for y, p in zip(ys, points, strict=True)],
               [p[3] - y for y, p in zip(ys, points, strict=True)]]
        ax.errorbar(xs, ys, yerr=err, marker="o", capsize=3, color=f"C{i}", label=task.label)
        for x, y, *_, rid in points:
            if rid not in named:  # each row named once, by its first task's point
                named.add(rid)
                ax.annotate(rid, (x, y), textcoords="offset points", xytext=(4, 4),
                            fontsize=7)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlim(-5, 105)
    ax.set_ylim(-3, 103)  # a point at 0 or 100 shows whole
    ax.set_xlabel("control steps with depth available (z_mod = 1), % (mean per row)")
    ax.set_ylabel("mean score (95% t interval)")
    ax.set_title("score against the share of frames with depth", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)  # a reader never sees half a picture
    return path
