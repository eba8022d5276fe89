"""One closed-loop episode: read -> health -> (chunk) -> executor -> command -> record.

The loop stays small on purpose (cf. openpi's client runtime): each stage lives in its
own module and the loop only passes values between them. Everything a step produced
goes into one `StepRecord` that subscribers (recorder, summary, audit) receive.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stack.runtime.channel import Request, SimulatedInference, ThreadedInference
from stack.runtime.observation import policy_observation
from stack.runtime.step import SafetyEvent, StepRecord, StepSubscriber
from stack.runtime.summary import CommandAudit, EventLog


@dataclass
class EpisodeParts:
    """What an episode runs with; built by stack/setup/assemble.py from the run config."""

    robot: Any  # a robots.aloha backend (Robot protocol + advance() on the twin)
    policy: Any  # the policy face (DESIGN.md section 8)
    executor: Any  # stack.executor.Executor
    safety: Any  # stack.runtime.supervision.Supervision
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
    pending_t: float | None = None  # robot time of the request in flight
    unavailable = False  # the policy has not answered since its last failure
    try:
        for step in range(parts.max_steps):
            t_step = time.monotonic()
            obs = robot.read()
            t = robot.now()
            events: list[SafetyEvent] = []

            chunk, failure = _poll(inference, step)
            if failure:
                ex.cancel_request()
                pending_t = None
            if chunk is not None:
                pending_t, unavailable = None, False
                events += _offer(chunk, t, ex, safety)

            verdict = safety.observe(t, obs, robot.link(), pending_t, ex)
            events += verdict.events
            z_mod = verdict.z_mod if parts.depth_enabled else 0

            pin, req_z = None, None
            asking = verdict.probe_policy or (not verdict.hold and ex.wants_chunk(step))
            if asking and not inference.in_flight and not verdict.abort and not failure:
                pin = _policy_input(obs, parts.prompt, policy, verdict.depth_cams if z_mod else [])
            if pin is not None and _frame_missing(pin, policy):
                pin = None  # a camera has no frame yet: ask next step; the monitors judge it
            if pin is not None:
                req_z = z_mod if pin["depth"] else 0  # no depth frame this step: RGB only
                guide = ex.begin_request(step, inference.delay_steps())
                if not getattr(policy, "supports_guidance", False):
                    guide = None
                failure = _submit(
                    inference, Request(step, pin, req_z, call_seed(seed, step), guide)
                )
                if failure:
                    ex.cancel_request()
                else:
                    pending_t = t
                    if chunk is None:  # a zero-delay chunk is usable at once
                        chunk, _ = _poll(inference, step)
                        if chunk is not None:
                            pending_t = None
                            events += _offer(chunk, t, ex, safety)

            if failure and not unavailable:  # once per outage, not every step of it
                events.append(SafetyEvent(t, "policy_unavailable", failure))
            unavailable = unavailable or bool(failure)

            out = ex.step(step, obs.qpos)
            robot.command(out.q_command)
            safety.executed(out)
            # The supervisor's safe_hold/resume are the record; the executor's echo is not.
            events += [e for e in out.events if e.kind not in ("safe_hold", "resume")]
            if verdict.abort:
                end_reason = f"aborted: {verdict.abort}"

            score = _score(robot)
            rec = StepRecord(
                step=step, t=t, obs=obs, q_measured=obs.qpos, q_policy=out.q_policy,
                q_limited=out.q_limited, q_command=out.q_command, z_mod=z_mod, chunk=chunk,
                health=verdict.health, events=events, ground_truth=_ground_truth(robot),
                subgoals=score.subgoals if score else {}, policy_input=pin,
                request_z_mod=req_z if pin is not None else None, holding=out.holding,
            )  # fmt: skip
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
        "measures": dict(score.measures) if score else {},
        "steps": log.steps,
        "sim_time_s": round(log.steps * dt, 4),
        "wall_time_s": round(time.monotonic() - wall0, 3),
        "end_reason": end_reason,
        "depth_available_fraction": round(log.depth_available_fraction, 4),
        "z_mod_switches": log.z_mod_switches,
        "holds": log.holds,
        "depth_requests_while_off": log.depth_requests_while_off,
        "modality_routing_without_depth": log.modality_routing_without_depth,
        "safety_events": log.events,
        "limit_violations": audit.violations,
        "non_finite_commands": audit.non_finite,
        "max_speed_ratio": round(audit.max_speed_ratio, 4),
        "command_digest": audit.digest,
        "recording": parts.meta.get("recording"),
        "executor": {**ex.stats.summary(), "replan": ex.schedule.replan},
    }
    for s in subs:
        s.finish(summary)
    return summary


def _offer(chunk: Any, t: float, ex: Any, safety: Any) -> list[SafetyEvent]:
    """A chunk reaches the executor only past the supervisor's check (NaN/Inf: hold)."""
    ok, events = safety.accept_chunk(chunk, t)
    if ok and ex.add_chunk(chunk.actions, chunk.obs_step, chunk.usable_step):
        safety.chunk_started()
    elif not ok:
        ex.cancel_request()
    return events


def _policy_input(obs: Any, prompt: str, policy: Any, depth_cams: list[str]) -> dict:
    raw = obs.policy_input(prompt, with_depth=bool(depth_cams))
    raw["depth"] = {c: d for c, d in raw["depth"].items() if c in depth_cams}
    return policy_observation(
        raw, getattr(policy, "image_size", None), getattr(policy, "cameras", None)
    )


def _frame_missing(pin: dict, policy: Any) -> bool:
    """A camera the policy reads gave no image: asking would be refused (or crash it)."""
    return any(c not in pin["images"] for c in getattr(policy, "cameras", None) or ())


def _transient_errors() -> tuple[type[BaseException], ...]:
    """A policy that does not answer (server gone, deadline passed) is not a crash: the
    loop drops the request and the watchdog decides."""
    from stack.transport.client import PolicyTimeout, RemotePolicyError

    return (PolicyTimeout, RemotePolicyError, TimeoutError, ConnectionError)


def _submit(inference: Any, req: Request) -> str:
    try:
        inference.submit(req)
    except _transient_errors() as e:
        return f"{type(e).__name__}: {e}"
    return ""


def _poll(inference: Any, step: int) -> tuple[Any, str]:
    try:
        return inference.poll(step), ""
    except _transient_errors() as e:
        return None, f"{type(e).__name__}: {e}"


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
