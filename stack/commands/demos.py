"""`stack demos`: scripted-expert episodes from the twin, written as a training dataset.

The episodes run through the same loop as any policy (executor included), so the
dataset's actions are commands the robot can follow. Depth is rendered under the
training noise model (pseudo-depth by default, as the paper trains on Depth-Anything
depth and deploys on a depth camera). Resumable: seeds already written are skipped.
Only successful episodes are kept, unless `--keep-failed`. With `--perturb STD` the arms
are pushed off the expert's path while its clean targets are recorded (DART,
`stack/data/perturb.py`).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import fields
from functools import partial
from pathlib import Path
from typing import Any

from stack.commands.common import check_writable, scene_overrides
from stack.data.dataset import (
    FORMAT,
    VERSION,
    DatasetInfo,
    DemoWriter,
    complete_episodes,
    episode_dir,
    failure,
    failure_path,
)
from stack.data.perturb import PerturbedRobot, SmoothOffset
from stack.errors import UserError
from stack.eval.workers import run_seeds
from stack.recorder.provenance import code_revision
from stack.runtime.progress import bar
from stack.runtime.summary import write_json_atomic
from stack.setup import assemble
from stack.setup.robots import make_backend


def _perturbed(std: float, robot: Any, seed: int) -> PerturbedRobot:
    return PerturbedRobot(robot, SmoothOffset(std, seed))


def run_key(ctx: assemble.RunContext, revision: str) -> dict[str, str] | None:
    """What makes an episode of a seed the same on a rerun: a clean commit and the same
    resolved config (a dirty tree's, or an unknown one's, need not be: None)."""
    if revision == "unknown" or revision.endswith("+dirty"):
        return None
    cfg = {k: v for k, v in ctx.cfg.as_dict().items() if k != "sources"}
    text = json.dumps(cfg, sort_keys=True, default=str)
    return {"code_revision": revision, "config": hashlib.sha256(text.encode()).hexdigest()[:16]}


def demo_episode(
    root: str,
    size: int,
    stride: int,
    keep_failed: bool,
    perturb: float,
    revision: str,
    key: dict[str, str] | None,
    ctx: assemble.RunContext,
    seed: int,
) -> dict[str, Any]:
    cams = list(ctx.cfg.robot.cameras)
    writer = DemoWriter(Path(root), seed, cams, size, stride=stride, keep_failed=keep_failed,
                        code_revision=revision)
    summary = assemble.run_one(
        ctx,
        seed,
        None,
        record=False,
        progress_desc=None,
        subscribers=[writer],
        wrap_robot=partial(_perturbed, perturb) if perturb > 0 else None,
    )
    if not writer.kept and key is not None:
        write_json_atomic(failure_path(Path(root), seed), {
            "seed": seed, "score": summary["score"], "subgoals": summary["subgoals"],
            "end_reason": summary["end_reason"], **key})
    return {
        "seed": seed,
        "success": summary["success"],
        "kept": writer.kept,
        "score": summary["score"],
    }


def _differences(old: DatasetInfo, new: DatasetInfo) -> str:
    """What a folder's dataset.json says against what this command would write."""
    out = []
    for f in fields(DatasetInfo):
        a, b = getattr(old, f.name), getattr(new, f.name)
        if a == b:
            continue
        if f.name == "scene":
            out.append(f"made in another twin scene: {a or 'not recorded'}, this one is {b}")
        else:
            out.append(f"{f.name} {a}, this command {b}")
    return "; ".join(out)


def _scene_digest(ctx: Any) -> str:
    backend = make_backend(ctx.cfg.robot, ctx.cfg.task, seed=0)
    try:
        backend.connect()  # builds the world; nothing renders until a frame is read
        return backend.scene_digest()
    finally:
        backend.close()


def demos_command(args: argparse.Namespace) -> int:
    overrides = [f"robot.twin.depth_noise.model={args.depth_noise}", *scene_overrides(args)]
    kwargs = dict(
        robot=args.robot,
        task=args.task,
        policy="scripted",
        faults=[],
        overrides=overrides,
        depth=True,
        realtime=False,
    )
    ctx = assemble.prepare(**kwargs)
    root = Path(args.out)
    info = _dataset_info(ctx, args)
    check_writable(root)  # only now: a command refused above leaves no folder behind
    info.write(root)

    have = len(complete_episodes(root))
    revision = code_revision()
    key = run_key(ctx, revision)
    todo = [s for s in range(args.seed, args.seed + args.episodes)
            if not (episode_dir(root, s) / "meta.json").exists()]

    def failed_before(seed: int) -> bool:  # the same run again fails again; another retries
        record = failure(root, seed)
        return (key is not None and record is not None and not args.keep_failed  # wanted
                and all(record.get(k) == v for k, v in key.items()))

    seeds = [s for s in todo if not failed_before(s)]
    fn = partial(
        demo_episode, str(root), args.image_size, args.stride, args.keep_failed, args.perturb,
        revision, key,
    )
    progress = bar(len(seeds), f"demos {ctx.task_name}", "episode")
    kept = failed = 0
    for _seed, r in run_seeds(ctx, kwargs, seeds, fn, args.workers):
        kept += r["kept"]
        failed += not r["success"]
        progress.update(1)
        progress.set_postfix_str(f"kept {kept}, failed {failed}")
    progress.close()
    total = len(complete_episodes(root))
    print(
        f"{root}: {total} episodes ({have} already there, {kept} new, {failed} failed and "
        f"{'kept' if args.keep_failed else 'skipped'}) of {ctx.task_name} at "
        f"{args.image_size} px, {args.depth_noise} depth, scene set {ctx.cfg.robot.twin.scene}"
        + (f", arms perturbed by {args.perturb} rad" if args.perturb else "")
        + (f"; {len(todo) - len(seeds)} seeds skipped: they failed before at this commit "
           f"and config ({root / 'failed'})" if len(todo) > len(seeds) else "")
    )
    sys.stdout.flush()
    return 0


def _dataset_info(ctx: assemble.RunContext, args: argparse.Namespace) -> DatasetInfo:
    """What the dataset at --out is; one already there must be the same to grow."""
    root = Path(args.out)
    info = DatasetInfo(
        FORMAT,
        VERSION,
        ctx.task_name,
        ctx.cfg.task.prompt,
        list(ctx.cfg.robot.cameras),
        args.image_size,
        ctx.cfg.robot.control_hz,
        args.depth_noise,
        args.robot,
        args.stride,
        args.perturb,
        _scene_digest(ctx),
        ctx.cfg.robot.twin.scene,
    )
    if (root / "dataset.json").exists():
        old = DatasetInfo.read(root)
        if old != info:
            raise UserError(
                f"{root} holds a different dataset ({_differences(old, info)}): "
                "pick another --out"
            )
    return info
