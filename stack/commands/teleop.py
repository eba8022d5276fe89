"""`stack teleop`: the leader arms drive the followers; each episode becomes a dataset
episode in `stack demos`' format (frames, measured state, commands, the prompt), which
`stack train` reads. An episode lasts the task's `episode_s` (or `--seconds`); there is no
start/stop key yet: the episode starts when the robot is connected."""

from __future__ import annotations

import argparse
from pathlib import Path

from stack.commands.common import check_writable
from stack.data.dataset import FORMAT, VERSION, DatasetInfo, DemoWriter, episode_dir
from stack.errors import UserError
from stack.setup import assemble
from stack.setup.teleop import LeaderPolicy


def teleop_command(args: argparse.Namespace) -> int:
    overrides = list(args.overrides)
    if args.seconds is not None:
        overrides.append(f"task.episode_s={args.seconds}")
    ctx = assemble.prepare(robot=args.robot, task=args.task, policy="scripted", faults=[],
                           overrides=overrides, depth=True, realtime=True)
    if ctx.cfg.robot.backend != "real":
        raise UserError(f"robot {args.robot} is a twin: teleoperation needs leader arms "
                        "(a real robot, or `stack emulate`'s config)")
    leaders = LeaderPolicy()
    ctx.policy = leaders
    root = Path(args.out)
    cams = list(ctx.cfg.robot.cameras)
    info = DatasetInfo(FORMAT, VERSION, ctx.task_name, ctx.cfg.task.prompt, cams,
                       args.image_size, ctx.cfg.robot.control_hz, "real", str(args.robot),
                       args.stride)
    if (root / "dataset.json").exists() and DatasetInfo.read(root) != info:
        raise UserError(f"{root} holds a different dataset: pick another --out")
    check_writable(root)
    info.write(root)
    for k in range(args.episodes):
        seed = args.seed + k
        while (episode_dir(root, seed) / "meta.json").exists():
            seed += 1  # never overwrite an episode
        writer = DemoWriter(root, seed, cams, args.image_size, stride=args.stride,
                            keep_failed=True)  # no scorer on a real robot: keep them all
        summary = assemble.run_one(ctx, seed, None, record=False,
                                   progress_desc=f"teleop {k + 1}/{args.episodes}",
                                   subscribers=[writer], wrap_robot=leaders.bind)
        print(f"episode s{seed}: {summary['steps']} steps, {summary.get('end_reason', '')}, "
              f"{len(summary['safety_events'])} safety events", flush=True)
    print(f"{root}: {args.episodes} teleoperated episodes of {ctx.task_name}")
    return 0
