"""routing.png: expert usage as the paper draws it (`stack review --routing`).

Top left, the overall usage per expert (general experts blue, modality experts orange);
then heatmaps of usage per task (its prompt), per subgoal being worked on and per z_mod:
a row per group, a column per expert, each row a distribution (its share in the cell),
with its number of dispatches on the right. Usage comes from `stack.eval.routing.usage`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display, no GUI toolkit
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _labels(u: dict[str, Any]) -> list[str]:
    g = u["n_general"]
    return [f"G{e}" if e < g else f"M{e - g}" for e in range(g + u["n_modality"])]


def _overall(ax: Any, u: dict[str, Any]) -> None:
    g, share = u["n_general"], np.asarray(u["overall"])
    colours = ["tab:blue" if e < g else "tab:orange" for e in range(len(share))]
    ax.bar(range(len(share)), 100 * share, color=colours)
    ax.axhline(100 / len(share), color="gray", lw=0.8, ls="--")  # uniform
    ax.set_xticks(range(len(share)), _labels(u), fontsize=8)
    ax.set_ylabel("dispatches (%)")
    ax.set_title(f"overall: {u['dispatches']} dispatches, {u['chunks']} chunks, "
                 f"{u['episodes']} episodes", fontsize=9)


def _heatmap(ax: Any, u: dict[str, Any], kind: str, title: str) -> None:
    rows = u[f"by_{kind}"]
    names = list(rows)
    m = 100 * np.array([rows[k]["usage"] for k in names]).reshape(len(names), -1)
    ax.imshow(m, cmap="viridis", vmin=0, vmax=max(1.0, float(m.max())), aspect="auto")
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            ax.text(j, i, f"{m[i, j]:.0f}", ha="center", va="center", fontsize=7,
                    color="white" if m[i, j] < 0.6 * m.max() else "black")
        ax.text(m.shape[1] - 0.4, i, f" n={rows[names[i]]['dispatches']}", va="center",
                fontsize=7)
    ax.axvline(u["n_general"] - 0.5, color="white", lw=1.5)  # general | modality
    ax.set_xticks(range(m.shape[1]), _labels(u), fontsize=8)
    ax.set_yticks(range(len(names)), [_short(n) for n in names], fontsize=8)
    ax.set_title(title, fontsize=9)


def _short(text: str, width: int = 42) -> str:
    return text if len(text) <= width else text[: width - 1] + "…"


def plot(u: dict[str, Any], out: Path) -> Path:
    """Draw the usage figure to `out` (PNG), written whole or not at all."""
    rows = [len(u["by_task"]), len(u["by_subgoal"]), len(u["by_z_mod"])]
    fig, axes = plt.subplots(2, 2, figsize=(12, 3.0 + 0.35 * (max(rows[:2]) + rows[2])),
                             layout="constrained")
    _overall(axes[0, 0], u)
    _heatmap(axes[0, 1], u, "task", "usage per task (%), over layers, steps, draws")
    _heatmap(axes[1, 0], u, "subgoal", "usage per subgoal being worked on (%)")
    _heatmap(axes[1, 1], u, "z_mod", "usage per z_mod (%): 1 depth present, 0 absent")
    fig.suptitle("CoRE expert utilization U_e = N_e / sum N (G: general, M: modality experts)",
                 fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp.png")
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, out)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return out
