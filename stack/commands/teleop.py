"""`stack teleop`: the leader arms drive the followers; each episode becomes a dataset
episode in `stack demos`' format (frames, measured state, commands, the prompt), which
`stack train` reads. The operator starts each episode (a key or pedal, or both leader
grippers squeezed shut: `stack.setup.operator`) and may end it early, keep it or throw it
away; otherwise it lasts the task's `episode_s` (or `--seconds`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from stack.commands.common import check_writable
from stack.data.dataset import FORMAT, VERSION, DatasetInfo, DemoWriter, episode_dir
from stack.errors import UserError
from stack.recorder.provenance import code_revision
from stack.setup import assemble
from stack.setup.operator import DISCARD, QUIT, make_operator, start_mode
from stack.setup.teleop import LeaderPolicy, SessionOver


def teleop_command(args: argparse.Namespace) -> int:
    start = start_mode(args.start)
    overrides = list(args.overrides)
    if args.seconds is not None:
        overrides.append(f"task.episode_s={args.seconds}")
    ctx = assemble.prepare(robot=args.robot, task=args.task, policy="scripted", faults=[],
                           overrides=overrides, depth=True, realtime=True)
    if ctx.cfg.robot.backend != "real":
        raise UserError(f"robot {args.robot} is a twin: teleoperation needs leader arms "
                        "(a real robot, or `stack emulate`'s config)")
    root = Path(args.out)
    cams = list(ctx.cfg.robot.cameras)
    info = DatasetInfo(FORMAT, VERSION, ctx.task_name, ctx.cfg.task.prompt, cams,
                       args.image_size, ctx.cfg.robot.control_hz, "real", str(args.robot),
                       args.stride)
    if (root / "dataset.json").exists() and DatasetInfo.read(root) != info:
        raise UserError(f"{root} holds a different dataset: pick another --out")
    check_writable(root)
    leaders = LeaderPolicy()
    ctx.policy = leaders
    operator = make_operator(start, leaders.gripper_openings)
    info.write(root)

    def started(robot, seed):  # connected, torque on, nothing commanded yet: wait here
        robot = leaders.bind(robot, seed)
        if not operator.wait_start():
            raise SessionOver
        return robot

    kept, seed, revision = 0, args.seed, code_revision()
    try:
        while kept < args.episodes:
            while (episode_dir(root, seed) / "meta.json").exists():
                seed += 1  # never overwrite an episode
            # no scorer on a real robot: keep every episode the operator does not throw away
            writer = DemoWriter(root, seed, cams, args.image_size, stride=args.stride,
                                keep=lambda s: s["end_reason"] != DISCARD,
                                code_revision=revision)
            try:
                summary = assemble.run_one(ctx, seed, None, record=False,
                                           progress_desc=f"teleop {kept + 1}/{args.episodes}",
                                           subscribers=[writer], wrap_robot=started,
                                           stop=operator.stop_reason)
            except SessionOver:
                break
            kept += writer.kept
            print(f"episode s{seed}: {summary['steps']} steps, {summary['end_reason']}, "
                  f"{len(summary['safety_events'])} safety events"
                  f"{'' if writer.kept else ', thrown away'}", flush=True)
            seed += 1
            if summary["end_reason"] == QUIT:
                break
    finally:
        operator.close()
    print(f"{root}: {kept} teleoperated episodes of {ctx.task_name} recorded")
    return 0
