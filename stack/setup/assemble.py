"""Build what an episode runs with from the run config: robot, policy, executor, safety.

`prepare()` checks every input (configs, overrides, policy, fault specs, hardware)
before anything is written, so bad input fails fast with one line; `run_one()` then
builds the per-episode parts (the twin is re-seeded per episode) and runs it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robots.aloha.interface import Robot
from stack.errors import UserError
from stack.executor import Executor
from stack.faults.plan import FaultPlan
from stack.runtime.episode import EpisodeParts, run_episode
from stack.runtime.loop_safety import LoopSafety
from stack.runtime.process import release_freed_memory
from stack.runtime.progress import EpisodeProgress
from stack.setup import policies
from stack.setup.run_config import RunConfig, load_run_config

if TYPE_CHECKING:  # the face's type only: importing policy/ loads torch
    from policy.face import PolicyFace


@dataclass
class RunContext:
    cfg: RunConfig
    choice: policies.PolicyChoice
    faults: list[Any]
    depth: bool
    realtime: bool
    policy: PolicyFace | None = None  # loaded once; None: the scripted expert (of each world)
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
        ctx.policy = policies.load(choice, scripted_factory=None, transport=transport,
                                   trace_routing=cfg.recording.routing_trace)
        _check_cameras(ctx.policy, choice.label, robot, cfg.robot.cameras)
    ctx.extra.update(transport=transport, publish=publish)
    return ctx


def _check_cameras(policy: PolicyFace, label: str, robot: str, cameras: list[str]) -> None:
    """A policy fed by cameras the robot does not have would only ever hold (no frames)."""
    missing = [c for c in policy.cameras if c not in cameras]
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
    instrument: Callable[[EpisodeParts], None] | None = None,
    stop: Callable[[], str | None] | None = None,
) -> dict[str, Any]:
    """One episode. `wrap_robot(robot, seed)` may wrap the connected robot (a twin-only
    tool such as `stack.data.perturb`, or teleop waiting for its operator's start); fault
    injection wraps outside it. `instrument` sees the assembled parts before the first step
    (`stack bench episode` times them). `stop()`, asked every step, ends the episode with
    the reason it returns (a teleoperator's key)."""
    from stack.setup.robots import make_backend

    cfg = ctx.cfg
    robot = make_backend(cfg.robot, cfg.task, seed=seed, source=cfg.sources["task"])
    closers: list[Callable[[], None]] = []
    try:
        robot.connect()
        if wrap_robot is not None:
            robot = wrap_robot(robot, seed)
        robot, policy = _with_faults(ctx, robot, seed)
        parts = _parts(ctx, robot, policy, seed)
        recorder = _subscribe(ctx, parts, out_dir if record else None, progress_desc, closers)
        parts.subscribers[:0] = list(subscribers)
        parts.stop = stop
        if instrument is not None:
            instrument(parts)
        summary = run_episode(parts, seed)
        if recorder is not None:
            summary["recorder"] = recorder.status  # written, dropped, error: was it all kept?
        return summary
    finally:
        for close in closers:
            close()
        robot.close()
        release_freed_memory()  # a long run's resident memory must not climb (the soak)


def _with_faults(ctx: RunContext, robot: Robot, seed: int) -> tuple[Robot, PolicyFace]:
    """The episode's faults, each where it happens: camera faults in the twin's sensor
    layer (or, without one, a wrapper around the robot), link and joint faults around the
    robot, policy faults around the policy."""
    plan = FaultPlan(ctx.faults, seed=seed, cameras=ctx.cfg.robot.cameras)
    twin = robot.twin
    if twin is not None:
        for injector in plan.camera_injectors():
            twin.add_fault(injector)
    robot = plan.wrap_robot(robot, with_cameras=twin is None)
    policy = ctx.policy if ctx.policy is not None else robot.scripted_policy()
    return robot, plan.wrap_policy(policy, clock=robot.now, realtime=ctx.realtime)


def _parts(ctx: RunContext, robot: Robot, policy: PolicyFace, seed: int) -> EpisodeParts:
    cfg, desc, dt = ctx.cfg, robot.description, ctx.cfg.control_dt
    executor = Executor(cfg.executor, desc, robot.kinematics_model(), control_dt=dt,
                        chunk_rows=policy.horizon)
    meta = {
        "robot": cfg.robot_name,
        "task": cfg.task.name,
        "policy": ctx.policy_label,
        "policy_note": ctx.policy_note,
        "seed": seed,
        "fabric": cfg.task.fabric,
        "config": cfg.as_dict(),
        "control_dt": dt,
        "joint_names": list(desc.joint_names),
        "cameras": list(desc.cameras),
        "model": robot.kinematics_model(),
        "faults": list(ctx.faults),
        "num_action_tokens": policy.num_action_tokens,
        "scene": robot.twin.scene() if robot.twin is not None else None,  # the twin's draw
    }
    return EpisodeParts(
        robot=robot,
        policy=policy,
        executor=executor,
        safety=LoopSafety.build(cfg.safety, policy, desc, cfg.robot, ctx.depth),
        prompt=cfg.task.prompt,
        control_dt=dt,
        max_steps=cfg.max_steps,
        settle_steps=round(cfg.task.settle_s / dt),
        delay_s=executor.latency_s(policy),
        realtime=ctx.realtime,
        # a fault wrapper reads the clock: only the bare local model computes beside
        infer_beside=policy is ctx.policy and policies.answers_from_input_alone(ctx.choice),
        max_missed=cfg.safety.supervisor.max_missed_deadlines,
        depth_enabled=ctx.depth,
        meta=meta,
    )


def _subscribe(ctx: RunContext, parts: EpisodeParts, out_dir: Path | None,
               progress_desc: str | None, closers: list[Callable[[], None]]) -> Any:
    """The run's own subscribers: the recording (returned), a progress bar, the zenoh
    streams; what must be closed after the episode goes to `closers`."""
    recorder = None
    if out_dir is not None:
        from stack.recorder import Recorder

        out_dir.mkdir(parents=True, exist_ok=True)
        parts.meta["recording"] = str(out_dir / "episode.rrd")
        period = ctx.cfg.robot.camera_period_s or ctx.cfg.safety.rgb.period_s
        recorder = Recorder(out_dir / "episode.rrd", images=ctx.cfg.recording,
                            camera_period_s=period)
        parts.subscribers.append(recorder)
    if progress_desc:
        parts.subscribers.append(EpisodeProgress(parts.max_steps, progress_desc))
    if ctx.extra.get("publish"):
        from stack.transport.session import load_config
        from stack.transport.streams import open_stream_publisher

        publisher = open_stream_publisher(ctx.cfg.robot_name, load_config(ctx.extra["transport"]))
        closers.append(publisher.close)
        parts.subscribers.append(publisher)
    return recorder
