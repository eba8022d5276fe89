"""train.png: a training run at a glance, redrawn from OUT/metrics.jsonl.

Left, the training loss and its flow-matching part per log window, with the held-out
flow-matching loss with depth and without (z_mod = 0) where validation ran; middle, the
learning rate per parameter group; right, the gradient norm before clipping.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display, no GUI toolkit
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import LogFormatter  # noqa: E402

PLOT = "train.png"


def _series(rows: list[dict[str, Any]], key: str) -> tuple[list[int], list[float]]:
    have = [r for r in rows if key in r]
    return [r["step"] for r in have], [r[key] for r in have]


def _losses(ax: Any, rows: list[dict[str, Any]]) -> None:
    ax.plot(*_series(rows, "loss"), color="tab:grey", lw=1, label="train: loss (all terms)")
    ax.plot(*_series(rows, "fm"), color="tab:blue", lw=1, label="train: flow matching")
    for key, colour, text in (("val_fm", "tab:green", "held-out: with depth"),
                              ("val_fm_no_depth", "tab:red", "held-out: without depth")):
        steps, vals = _series(rows, key)
        if steps:
            ax.plot(steps, vals, "o-", color=colour, ms=3, label=text)
    ax.set_yscale("log")
    for axis_set in (ax.yaxis.set_major_formatter, ax.yaxis.set_minor_formatter):
        axis_set(LogFormatter(labelOnlyBase=False))  # 1.5, not 1.5 x 10^0
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.legend(fontsize=7)


def _rates(ax: Any, rows: list[dict[str, Any]]) -> None:
    for group in rows[-1]["lr"]:
        ax.plot([r["step"] for r in rows], [r["lr"][group] for r in rows], label=group)
    ax.set_xlabel("step")
    ax.set_ylabel("learning rate")
    ax.legend(fontsize=7)


def plot(rows: list[dict[str, Any]], path: Path, title: str) -> Path:
    """Draw `rows` (metrics.jsonl's, at least one) into `path`, whole or not at all."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), gridspec_kw={"width_ratios": [1.6, 1, 1]})
    _losses(axes[0], rows)
    _rates(axes[1], rows)
    axes[2].plot(*_series(rows, "grad_norm"), color="tab:purple", lw=1)
    axes[2].set_xlabel("step")
    axes[2].set_ylabel("gradient norm (before clipping)")
    last, held = rows[-1], _series(rows, "val_fm")[1]
    val = f", held-out fm {held[-1]:.4f}" if held else ""
    fig.suptitle(f"{title}: step {last['step']}, loss {last['loss']:.4f}{val}")
    fig.tight_layout()
    tmp = path.with_name(path.name + ".partial.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)
    return path
