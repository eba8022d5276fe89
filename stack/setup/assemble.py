"""Build what an episode runs with from the run config: robot, policy, executor, safety.

`prepare()` checks every input (configs, overrides, policy, fault specs, hardware)
before anything is written, so bad input fails fast with one line; `run_one()` then
builds the per-episode parts (the twin is re-seeded per episode) and runs it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stack.errors import UserError
from stack.faults.plan import FaultPlan
from stack.runtime.episode import EpisodeParts, run_episode
from stack.runtime.progress import EpisodeProgress
from stack.runtime.supervision import Supervision
from stack.setup import policies
from stack.setup.run_config import RunConfig, load_run_config


@dataclass
class RunContext:
    cfg: RunConfig
    choice: policies.PolicyChoice
    faults: list[Any]
    depth: bool
    realtime: bool
    policy: Any = None  # loaded once; None for the scripted expert (bound to each world)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def task_name(self) -> str:
        return self.cfg.task.name

    @property
    def policy_label(self) -> str:
        return self.choice.label

    @property
    def policy_note(self) -> str:
        return self.choice.note


def prepare(
    *,
    robot: str,
    task: str,
    policy: str | None,
    faults: list[str],
    overrides: list[str],
    depth: bool,
    realtime: bool,
    transport: str = "default",
    publish: bool = False,
) -> RunContext:
    cfg = load_run_config(robot, task, overrides)
    if not depth and cfg.robot.backend == "twin":
        # depth off: a twin without depth cameras (nothing rendered, recorded or monitored);
        # a real robot's depth stream stays up, and z_mod = 0 keeps it from the policy
        cfg.robot.twin.camera.depth = False
    choice = policies.choose(policy, cfg.task.default_policy, cfg.task.name)
    parsed = parse_faults(faults, cfg.robot.cameras)
    from stack.setup.robots import check_backend

    # bad twin task parameters, or aloha_real without hardware, fail here
    check_backend(cfg.robot, cfg.task, source=cfg.sources["task"])
    if cfg.max_steps < 1:
        dt = cfg.control_dt
        raise UserError(f"task.episode_s = {cfg.task.episode_s:g} s is shorter than one control "
                        f"step ({dt:g} s): give at least {dt:g} s")
    if publish:
        from stack.transport.session import load_config

        load_config(transport)  # an unknown or bad transport config fails here, not mid-run
    # A real robot does not wait for a chunk: its loop keeps the wall clock and its policy
    # runs on its own worker (DESIGN.md section 3), with or without --realtime.
    realtime = realtime or cfg.robot.backend == "real"
    ctx = RunContext(cfg=cfg, choice=choice, faults=parsed, depth=depth, realtime=realtime)
    if choice.kind != "scripted":
        ctx.policy = policies.load(choice, scripted_factory=None, transport=transport)
        _check_cameras(ctx.policy, choice.label, robot, cfg.robot.cameras)
    ctx.extra.update(transport=transport, publish=publish)
    return ctx


def _check_cameras(policy: Any, label: str, robot: str, cameras: list[str]) -> None:
    """A policy fed by cameras the robot does not have would only ever hold (no frames)."""
    missing = [c for c in getattr(policy, "cameras", ()) if c not in cameras]
    if missing:
        raise UserError(
            f"policy {label} needs camera {missing[0]!r}, which robot {robot} does not have "
            f"(its cameras: {', '.join(cameras)}): use a policy trained on these cameras, or "
            "list the camera in robot.cameras"
        )


def parse_faults(specs: list[str], cameras: list[str]) -> list[str]:
    """Check the fault specs now; each episode builds its own seeded FaultPlan from them."""
    if specs:
        from stack.faults.grammar import parse_faults as parse

        parse(specs, cameras)
    return list(specs)


def run_one(
    ctx: RunContext,
    seed: int,
    out_dir: Path | None,
    *,
    record: bool,
    progress_desc: str | None,
    subscribers: Sequence[Any] = (),
    wrap_robot: Callable[[Any, int], Any] | None = None,
) -> dict[str, Any]:
    """One episode. `wrap_robot(robot, seed)` may wrap the connected robot (a twin-only
    tool such as `stack.data.perturb`); fault injection wraps outside it."""
    from stack.setup.robots import make_backend

    cfg = ctx.cfg
    robot = make_backend(cfg.robot, cfg.task, seed=seed, source=cfg.sources["task"])
    closers: list[Any] = []
    try:
        robot.connect()
        if wrap_robot is not None:
            robot = wrap_robot(robot, seed)
        plan = FaultPlan(ctx.faults, seed=seed, cameras=cfg.robot.cameras)
        sensor_hook = hasattr(robot, "add_fault")
        for injector in plan.camera_injectors() if sensor_hook else []:
            robot.add_fault(injector)
        robot = plan.wrap_robot(robot, with_cameras=not sensor_hook)
        policy = ctx.policy if ctx.policy is not None else robot.scripted_policy()
        policy = plan.wrap_policy(policy, clock=robot.now, realtime=ctx.realtime)
        desc = robot.description
        dt = cfg.control_dt
        from stack.executor import Executor

        executor = Executor(
            cfg.executor, desc, robot.kinematics_model(), control_dt=dt,
            chunk_rows=getattr(policy, "horizon", None),
        )
        max_steps = cfg.max_steps
        subscribers = list(subscribers)
        recorder = None
        meta = {
            "robot": ctx.cfg.robot_name,
            "task": cfg.task.name,
            "policy": ctx.policy_label,
            "policy_note": ctx.policy_note,
            "seed": seed,
            "config": cfg.as_dict(),
            "control_dt": dt,
            "joint_names": list(desc.joint_names),
            "cameras": list(desc.cameras),
            "model": robot.kinematics_model(),
            "faults": list(ctx.faults),
            "num_action_tokens": getattr(policy, "num_action_tokens", None),
        }
        if record and out_dir is not None:
            from stack.recorder import Recorder

            out_dir.mkdir(parents=True, exist_ok=True)
            meta["recording"] = str(out_dir / "episode.rrd")
            recorder = Recorder(out_dir / "episode.rrd")
            subscribers.append(recorder)
        if progress_desc:
            subscribers.append(EpisodeProgress(max_steps, progress_desc))
        if ctx.extra.get("publish"):
            from stack.transport.session import load_config
            from stack.transport.streams import open_stream_publisher

            publisher = open_stream_publisher(
                ctx.cfg.robot_name, load_config(ctx.extra["transport"])
            )
            closers.append(publisher.close)
            subscribers.append(publisher)
        parts = EpisodeParts(
            robot=robot,
            policy=policy,
            executor=executor,
            safety=Supervision.build(cfg.safety, policy, desc, cfg.robot, ctx.depth),
            description=desc,
            prompt=cfg.task.prompt,
            control_dt=dt,
            max_steps=max_steps,
            settle_steps=round(cfg.task.settle_s / dt),
            delay_s=executor.latency_s(policy),
            realtime=ctx.realtime,
            depth_enabled=ctx.depth,
            subscribers=subscribers,
            meta=meta,
        )
        summary = run_episode(parts, seed)
        if recorder is not None:
            summary["recorder"] = recorder.status  # written, dropped, error: was it all kept?
        return summary
    finally:
        for close in closers:
            close()
        robot.close()
