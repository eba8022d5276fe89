"""One closed-loop episode: read -> health -> z_mod -> channel -> executor -> guard ->
command -> record.

The loop stays small on purpose (cf. openpi's client runtime): each stage lives in its
own module and one step below reads top to bottom. Everything a step produced goes into
one `StepRecord` that subscribers (recorder, summary, audit) receive; the summary is
made from them after the loop (stack/runtime/summary.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from robots.aloha.interface import Observation, Robot, Score, TwinRobot
from stack.executor import ExecStep, Executor
from stack.runtime.channel import Exchange, PolicyChannel
from stack.runtime.frame_plan import FramePlan
from stack.runtime.loop_safety import LoopSafety, SafetyVerdict
from stack.runtime.pacing import LoopClock
from stack.runtime.step import StepRecord, StepSubscriber
from stack.runtime.summary import CommandAudit, EventLog, summarize

if TYPE_CHECKING:  # the face's type only: importing policy/ loads torch
    from policy.face import PolicyFace


@dataclass
class EpisodeParts:
    """What an episode runs with; built by stack/setup/assemble.py from the run config."""

    robot: Robot
    policy: PolicyFace
    executor: Executor
    safety: LoopSafety
    prompt: str
    control_dt: float
    max_steps: int
    settle_steps: int
    delay_s: float
    realtime: bool = False
    infer_beside: bool = False  # simulated time: the policy computes while the twin steps
    max_missed: int | None = None  # wall clock: more missed deadlines than this abort
    depth_enabled: bool = True
    stop: Callable[[], str | None] | None = None  # an operator's end (teleop): the reason
    subscribers: list[StepSubscriber] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)


def run_episode(parts: EpisodeParts, seed: int) -> dict[str, Any]:
    robot, ex, safety, twin = parts.robot, parts.executor, parts.safety, parts.robot.twin
    audit, log = CommandAudit.of(robot.description, parts.control_dt), EventLog()
    subs = [log, audit, *parts.subscribers]
    for s in subs:
        s.start(parts.meta)
    channel = PolicyChannel(parts.policy, ex, safety, prompt=parts.prompt, episode_seed=seed,
                            control_dt=parts.control_dt, delay_s=parts.delay_s,
                            realtime=parts.realtime, beside=parts.infer_beside)
    ending = Ending(parts.settle_steps, parts.max_missed)
    clock = LoopClock(parts.control_dt, twin, parts.realtime)
    planned = parts.realtime and twin is not None  # draw beside the loop what it will read
    if planned:
        cams = tuple(parts.policy.cameras) or tuple(robot.description.cameras)
        plan = FramePlan(channel, parts.control_dt, cams, [safety, *subs])
        channel.await_drawn = twin.plan_frames(plan)
    wall0 = time.monotonic()
    first = robot.read()
    ex.reset(first.qpos)
    if clock.wall:
        _draw_now(first)
    t0 = None  # the robot clock at the first step: records and events count from it
    try:
        for step in range(parts.max_steps):
            late = clock.start()                                                 # on time?
            obs = robot.read()                                                   # read
            t = robot.now()
            t0 = t if t0 is None else t0
            x = channel.receive(step, t)                                         # a chunk
            verdict = safety.observe(t, obs, robot.link(), channel.pending_since, ex,  # health
                                     check_frames=channel.may_ask(step, obs))
            z_mod = verdict.z_mod if parts.depth_enabled else 0                  # z_mod
            asked = channel.ask(x, step, t, obs, z_mod, verdict)                 # a request
            out = ex.step(step, obs.qpos)                   # blend -> limits -> ruckig -> guard
            robot.command(out.q_command)                                         # command
            safety.executed(out)
            score = twin.score() if twin else None
            rec = _record(step, t, t0, obs, out, z_mod, x, verdict, asked, score, twin, late)
            for s in subs:
                s.on_step(rec)
            if ending.reached(verdict, score, clock.missed, parts.stop):
                break
            clock.end()                                       # step the twin, keep the period
    finally:
        channel.close()
        if planned:
            twin.plan_frames(None)
    summary = summarize(parts.meta, seed, log, audit, score=ending.score,
                        end_reason=ending.reason, executor=ex, control_dt=parts.control_dt,
                        wall_s=time.monotonic() - wall0, loop=clock.summary(),
                        variation=twin.variation() if twin else {},
                        cameras=twin.camera_stats() if twin else {})
    for s in subs:
        s.finish(summary)
    return summary


class Ending:
    """Why the episode ended: an abort (safety's, or a loop that cannot keep time),
    success held for `settle_steps`, an operator's word (teleoperation), or time."""

    def __init__(self, settle_steps: int, max_missed: int | None = None) -> None:
        self.settle_steps = settle_steps
        self.max_missed = max_missed
        self.reason = "time limit"
        self.score: Score | None = None  # the last one
        self._success_steps = 0

    def reached(self, verdict: SafetyVerdict, score: Score | None, missed: int = 0,
                stop: Callable[[], str | None] | None = None) -> bool:
        self.score = score
        if verdict.abort:
            self.reason = f"aborted: {verdict.abort}"
            return True
        said = stop() if stop is not None else None
        if said:
            self.reason = said
            return True
        if self.max_missed is not None and missed > self.max_missed:
            self.reason = (f"aborted: the loop missed {missed} control deadlines "
                           f"(safety.supervisor.max_missed_deadlines = {self.max_missed})")
            return True
        self._success_steps = self._success_steps + 1 if score and score.success else 0
        if score and self._success_steps > self.settle_steps:
            self.reason = "success"
            return True
        return False


def _draw_now(obs: Observation) -> None:
    """Make a read's pixels now, before the clock starts. A renderer's first frame costs
    far more than the next (the twin's llvmpipe compiles its shaders: the first step's
    health check drew for 55-63 ms idle, a later one for 26-30), which step 0 would pay
    as a missed deadline. Step 0 reads the same capture, drawn."""
    for frame in obs.cams.values():
        _ = frame.rgb, frame.depth


def _record(step: int, t: float, t0: float, obs: Any, out: ExecStep, z_mod: int,
            x: Exchange, verdict: SafetyVerdict, asked: list, score: Score | None,
            twin: TwinRobot | None, late: float | None) -> StepRecord:
    """The step on the episode's clock (from its first step: the twin's sim time starts at
    0, a robot's monotonic clock at whatever the computer's uptime is)."""
    # The supervisor's safe_hold/resume are the record; the executor's echo is not.
    echo = [e for e in out.events if e.kind not in ("safe_hold", "resume")]
    # the channel's and safety's events carry the robot clock, the executor's its step x dt
    events = [*(replace(e, t=e.t - t0) for e in (*x.events, *verdict.events, *asked)), *echo]
    return StepRecord(
        step=step, t=t - t0, obs=obs, q_measured=obs.qpos, q_policy=out.q_policy,
        q_limited=out.q_limited, q_command=out.q_command, z_mod=z_mod, chunk=x.chunk,
        health=verdict.health, events=events,
        ground_truth=twin.ground_truth() if twin else {},
        subgoals=score.subgoals if score else {}, policy_input=x.sent,
        request_z_mod=x.sent_z_mod, holding=out.holding, lateness_s=late, clock_origin=t0,
    )  # fmt: skip
