"""`stack train --data DIR --config C --out DIR [--set key=value]... [--resume]`.

Single process on CPU or one GPU; under `torchrun --nproc_per_node N -m stack.cli train
...` every process trains on its slice of each batch (DDP) and rank 0 writes.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from stack.commands.common import add_overrides, check_writable
from stack.errors import UserError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--data",
        action="append",
        required=True,
        metavar="DIR",
        help="a `stack demos` dataset, or lerobot:PATH for a LeRobot v3 dataset (repeat to "
        "train on several)",
    )
    p.add_argument(
        "--config",
        required=True,
        metavar="C",
        help="training config (configs/train): core_tiny, dense_tiny, "
        "core_from_dense, or a YAML path",
    )
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: checkpoints/, final/, metrics.jsonl, train.rrd, train.png")
    add_overrides(p, "a training-config key (e.g. steps=2000, policy_overrides.p_drop=0.3)")
    p.add_argument(
        "--resume", action="store_true", help="continue from the latest checkpoint in --out"
    )
    p.add_argument(
        "--no-progress",
        dest="progress",
        action="store_false",
        help="no progress bar (the metrics still go to OUT/metrics.jsonl and OUT/train.rrd)",
    )


def _command_line(args: argparse.Namespace) -> str:
    parts = ["stack", "train"]
    for d in args.data:
        parts += ["--data", d]
    parts += ["--config", args.config, "--out", args.out]
    for s in args.overrides:
        parts += ["--set", s]
    return shlex.join(parts)


def train_command(args: argparse.Namespace) -> int:
    from stack.train import load_train_config, prepare, train

    cfg, path = load_train_config(args.config, args.overrides)
    for d in args.data:
        folder = d.removeprefix("lerobot:")
        if not Path(folder).is_dir():
            raise UserError(
                f"--data {d}: {folder} is not a folder: pass a `stack demos` dataset or "
                "lerobot:PATH"
            )
    out = Path(args.out)
    meta = {"trained_by": "stack train", "command": _command_line(args), "config_file": str(path)}
    run = prepare(cfg, list(args.data), out, args.resume, meta)
    try:
        # Only now, with the data, config and --out checked: a rejected run makes no folder.
        check_writable(out)
        if run.place.main:
            n_params = sum(p.numel() for p in run.model.parameters()) / 1e6
            eps = sum(d["episodes"] for d in run.meta["data"])
            print(
                f"training {run.meta['policy_config']} ({n_params:.2f} M parameters) on "
                f"{len(run.train_ids)} frames of {eps} episodes, {run.place.describe()}, "
                f"from step {run.start} to {cfg.steps} -> {out}",
                file=sys.stderr,
            )
        if run.start >= cfg.steps:
            print(
                f"{out}: already trained to step {run.start} of {cfg.steps}: nothing to do "
                "(raise --set steps=N to train on)"
            )
        last = train(run, out, progress=args.progress)
        if run.place.main and last:
            util = "; ".join(
                f"L{layer} " + " ".join(f"{u:.2f}" for u in us)
                for layer, us in zip(last["core_layers"], last["expert_util"], strict=True)
            )
            print(
                f"{out / 'final'}: {run.meta['policy_config']} trained to step {cfg.steps} "
                f"(batch {cfg.batch}, {run.place.describe()}) in "
                f"{last['elapsed_s'] / 60:.1f} min; last loss {last['loss']:.4f} "
                f"(fm {last['fm']:.4f}){'; experts ' + util if util else ''}"
            )
            sys.stdout.flush()
    finally:
        run.place.close()
    return 0
