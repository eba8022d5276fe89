"""One closed-loop episode: read -> health -> (chunk) -> executor -> command -> record.

The loop stays small on purpose (cf. openpi's client runtime): each stage lives in its
own module and the loop only passes values between them. Everything a step produced
goes into one `StepRecord` that subscribers (recorder, summary, audit) receive.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stack.inference import Request, SimulatedInference, ThreadedInference
from stack.preprocess import policy_observation
from stack.step import SafetyEvent, StepRecord, StepSubscriber
from stack.summary import CommandAudit, EventLog


@dataclass
class EpisodeResult:
    summary: dict[str, Any]
    out_dir: Path | None


@dataclass
class EpisodeParts:
    """What an episode runs with; built by stack/assemble.py from the run config."""

    robot: Any  # a robots.aloha backend (Robot protocol + advance() on the twin)
    policy: Any  # the policy face (DESIGN.md section 8)
    executor: Any  # stack.executor.Executor
    safety: Any  # stack.supervision.Supervision
    description: Any  # robots.aloha.description.AlohaDescription
    prompt: str
    control_dt: float
    max_steps: int
    settle_steps: int
    delay_s: float
    realtime: bool = False
    depth_enabled: bool = True
    subscribers: list[StepSubscriber] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)


def call_seed(episode_seed: int, step: int) -> int:
    """The policy's noise seed for the chunk requested at `step`: a function of both."""
    return (episode_seed * 1_000_003 + step) % (2**31)


def run_episode(parts: EpisodeParts, seed: int) -> dict[str, Any]:
    robot, ex, policy, safety = parts.robot, parts.executor, parts.policy, parts.safety
    dt = parts.control_dt
    audit = CommandAudit(parts.description.lo, parts.description.hi, parts.description.vmax, dt)
    log = EventLog()
    subs = [log, audit, *parts.subscribers]
    for s in subs:
        s.start(parts.meta)

    step = 0
    inference = (
        ThreadedInference(policy, dt, step_clock=lambda: step)
        if parts.realtime
        else SimulatedInference(policy, dt, parts.delay_s)
    )
    wall0 = time.monotonic()
    obs = robot.read()
    ex.reset(obs.qpos)
    success_steps = 0
    end_reason = "time limit"
    score = None
    try:
        for step in range(parts.max_steps):
            t_step = time.monotonic()
            obs = robot.read()
            verdict = safety.observe(obs, step=step, inference=inference, executor=ex)
            z_mod = verdict.z_mod if parts.depth_enabled else 0
            events = list(verdict.events)

            chunk = inference.poll(step)
            if chunk is not None:
                events += safety.check_chunk(chunk, t=obs.stamp)
                if safety.chunk_ok(chunk):
                    ex.add_chunk(chunk.actions, chunk.obs_step, chunk.usable_step)
            pin = None
            if not verdict.hold and not inference.in_flight and ex.wants_chunk(step):
                delay = inference.delay_steps()
                pin = policy_observation(
                    obs.policy_input(parts.prompt, with_depth=z_mod == 1),
                    getattr(policy, "image_size", None),
                    getattr(policy, "cameras", None),
                )
                guide = ex.begin_request(step, delay)
                if not getattr(policy, "supports_guidance", False):
                    guide = None
                inference.submit(Request(step, pin, z_mod, call_seed(seed, step), guide))
                if chunk is None:  # a zero-delay chunk is usable at once
                    chunk = inference.poll(step)
                    if chunk is not None:
                        events += safety.check_chunk(chunk, t=obs.stamp)
                        if safety.chunk_ok(chunk):
                            ex.add_chunk(chunk.actions, chunk.obs_step, chunk.usable_step)

            out = ex.step(step, obs.qpos)
            robot.command(out.q_command)
            events += list(out.events)
            if verdict.abort:
                end_reason = f"aborted: {verdict.abort}"

            score = _score(robot)
            rec = StepRecord(
                step=step,
                t=obs.stamp,
                obs=obs,
                q_measured=obs.qpos,
                q_policy=out.q_policy,
                q_limited=out.q_limited,
                q_command=out.q_command,
                z_mod=z_mod,
                chunk=chunk,
                health=verdict.health,
                events=[e if isinstance(e, SafetyEvent) else SafetyEvent(**e) for e in events],
                ground_truth=_ground_truth(robot),
                subgoals=score.subgoals if score else {},
                policy_input=pin,
            )
            for s in subs:
                s.on_step(rec)

            if verdict.abort:
                break
            success_steps = success_steps + 1 if score and score.success else 0
            if score and success_steps > parts.settle_steps:
                end_reason = "success"
                break
            _advance(robot, dt, t_step, parts.realtime)
    finally:
        inference.close()

    summary = {
        "robot": parts.meta.get("robot"),
        "task": parts.meta.get("task"),
        "policy": parts.meta.get("policy"),
        "policy_note": parts.meta.get("policy_note", ""),
        "seed": seed,
        "success": bool(score.success) if score else False,
        "score": float(score.score) if score else 0.0,
        "subgoals": dict(score.subgoals) if score else {},
        "steps": log.steps,
        "sim_time_s": round(log.steps * dt, 4),
        "wall_time_s": round(time.monotonic() - wall0, 3),
        "end_reason": end_reason,
        "depth_available_fraction": round(log.depth_available_fraction, 4),
        "z_mod_switches": log.z_mod_switches,
        "safety_events": log.events,
        "limit_violations": audit.violations,
        "non_finite_commands": audit.non_finite,
        "max_speed_ratio": round(audit.max_speed_ratio, 4),
        "command_digest": audit.digest,
        "recording": parts.meta.get("recording"),
    }
    for s in subs:
        s.finish(summary)
    return summary


def _score(robot: Any) -> Any:
    fn = getattr(robot, "score", None)
    return fn() if fn else None


def _ground_truth(robot: Any) -> dict[str, np.ndarray]:
    fn = getattr(robot, "ground_truth", None)
    return fn() if fn else {}


def _advance(robot: Any, dt: float, t_step: float, realtime: bool) -> None:
    """Move the clock one control period: step the twin, and on the wall clock also wait."""
    advance = getattr(robot, "advance", None)
    if advance is not None:
        advance(dt)
    if realtime or advance is None:
        left = dt - (time.monotonic() - t_step)
        if left > 0:
            time.sleep(left)
