"""The policy channel: the life of a chunk request, from asking to an answer.

    ask -> in flight -> answered: checked by safety, then handed to the executor
                     -> failed:   dropped (the next step may ask again); the outage is
                                  reported once, not at every step of it

Two clocks (DESIGN.md section 3), one channel. On simulated time the chunk computed from
the observation at `obs_step` is held back until `obs_step + delay_steps`, so an
evaluation is deterministic for a seed and runs as fast as the CPU allows
(`SimulatedInference`); a policy whose answer depends on its arguments alone may compute
beside the loop meanwhile (`beside`: the same chunks at the same steps, on the second
core). On the wall clock the policy runs on its own thread and the chunk is usable when
it arrives (`ThreadedInference`).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from robots.aloha.interface import Observation
from safety.events import POLICY_UNAVAILABLE, Event
from stack.errors import PolicyUnavailable
from stack.executor import Executor
from stack.runtime.loop_safety import LoopSafety, SafetyVerdict
from stack.runtime.observation import policy_observation
from stack.runtime.step import ChunkEvent

if TYPE_CHECKING:  # the face's type only: importing policy/ loads torch
    from policy.face import PolicyFace

# Longest a request waits for the twin's camera thread to draw its frames (0.5 s at
# 50 Hz); past it the loop's thread draws them (a plan that missed, a stalled thread).
MAX_FRAME_WAIT_STEPS = 25

# A policy that does not answer (server gone, deadline passed) is not a crash: the
# channel drops the request and the watchdog decides.
NOT_ANSWERED = (PolicyUnavailable, TimeoutError, ConnectionError)


@dataclass
class Request:
    obs_step: int
    policy_input: dict
    z_mod: int
    seed: int
    guide: dict | None


def call_seed(episode_seed: int, step: int) -> int:
    """The policy's noise seed for the chunk requested at `step`: a function of both."""
    return (episode_seed * 1_000_003 + step) % (2**31)


class Inference(Protocol):
    """How a request reaches the policy: on simulated time or on its own thread."""

    @property
    def in_flight(self) -> bool: ...

    def delay_steps(self) -> int: ...

    def submit(self, req: Request) -> None: ...

    def poll(self, step: int) -> ChunkEvent | None: ...

    def close(self) -> None: ...


def _chunk(out: dict, req: Request, usable_step: int, latency_s: float) -> ChunkEvent:
    actions = np.asarray(out["actions"], dtype=np.float32)
    return ChunkEvent(
        actions=actions,
        obs_step=req.obs_step,
        usable_step=usable_step,
        latency_s=latency_s,
        routing=list(out.get("routing") or []),
        routing_trace=out.get("routing_trace"),
    )


class SimulatedInference:
    """Inference with a simulated latency of `delay_s` (plus injected stalls).

    `beside=True`: `submit` hands the request to a worker thread and returns; the loop
    waits for the answer only at the first step the chunk could be used (`obs_step +
    delay_steps`), so the policy computes while the loop steps the twin (MuJoCo and
    torch release the GIL). What the chunk is and when it is used do not change. Only
    for a policy whose `infer` reads nothing but its arguments (a local model): never
    the scripted expert (it reads the twin, which the loop is stepping), a fault wrapper
    (it reads the clock) or a remote policy (its failures belong to the step that asked).
    """

    def __init__(self, policy: PolicyFace, control_dt: float, delay_s: float,
                 beside: bool = False) -> None:
        self.policy = policy
        self.dt = control_dt
        self.delay_s = delay_s
        self._pending: ChunkEvent | None = None
        self._worker = (ThreadPoolExecutor(1, thread_name_prefix="policy-beside")
                        if beside and self.delay_steps() > 0 else None)
        self._computing: tuple[Request, Future] | None = None

    @property
    def in_flight(self) -> bool:
        return self._pending is not None or self._computing is not None

    def delay_steps(self) -> int:
        return math.ceil(self.delay_s / self.dt - 1e-9)

    def submit(self, req: Request) -> None:
        if self._worker is None:
            self._pending = self._answered(req, self._infer(req))
        else:
            self._computing = (req, self._worker.submit(self._infer, req))

    def poll(self, step: int) -> ChunkEvent | None:
        if self._computing is not None and step >= self._computing[0].obs_step + self.delay_steps():
            req, answer = self._computing
            self._computing = None
            self._pending = self._answered(req, answer.result())  # its error surfaces here
        if self._pending is not None and step >= self._pending.usable_step:
            chunk, self._pending = self._pending, None
            return chunk
        return None

    def close(self) -> None:
        if self._worker is not None:
            self._worker.shutdown(wait=True, cancel_futures=True)
            self._computing = None

    def _infer(self, req: Request) -> dict:
        return self.policy.infer(req.policy_input, z_mod=req.z_mod, seed=req.seed,
                                 guide=req.guide)

    def _answered(self, req: Request, out: dict) -> ChunkEvent:
        # A stalled or slow policy (a fault, or a remote server) reports its extra time.
        extra = float((out.get("timing") or {}).get("simulated_extra_s", 0.0))
        latency = self.delay_s + extra
        usable = req.obs_step + math.ceil(latency / self.dt - 1e-9)
        return _chunk(out, req, usable, latency)


class ThreadedInference:
    """Inference on its own thread (`--realtime`, the real robot): latency is real."""

    def __init__(self, policy: PolicyFace, control_dt: float,
                 step_clock: Callable[[], int]) -> None:
        self.policy = policy
        self.dt = control_dt
        self.step_clock = step_clock  # () -> the current control step
        self._lock = threading.Lock()
        self._done: ChunkEvent | None = None
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._measured: list[float] = []

    @property
    def in_flight(self) -> bool:
        return self._thread is not None

    def delay_steps(self) -> int:
        """Expected delay, from the median of measured latencies (no running max: one
        cold-start spike must not inflate every later estimate, DESIGN.md section 14)."""
        if not self._measured:
            return 0
        return math.ceil(float(np.median(self._measured[-20:])) / self.dt - 1e-9)

    def submit(self, req: Request) -> None:
        t0 = time.monotonic()

        def work() -> None:
            try:
                out = self.policy.infer(
                    req.policy_input, z_mod=req.z_mod, seed=req.seed, guide=req.guide
                )
                latency = time.monotonic() - t0
                chunk = _chunk(out, req, self.step_clock(), latency)
                with self._lock:
                    self._done = chunk
                    self._measured.append(latency)
            except BaseException as e:  # surfaced on the loop thread by poll()
                with self._lock:
                    self._error = e

        self._thread = threading.Thread(target=work, name="policy-inference", daemon=True)
        self._thread.start()

    def poll(self, step: int) -> ChunkEvent | None:
        with self._lock:
            chunk, self._done = self._done, None
            error, self._error = self._error, None
        if error is not None:
            self._thread = None
            raise error
        if chunk is not None:
            chunk.usable_step = step
            self._thread = None
        return chunk

    def close(self) -> None:
        if self._thread is not None:
            self._thread.join(timeout=5.0)


@dataclass
class Exchange:
    """What passed between the loop and the policy at one control step."""

    chunk: ChunkEvent | None = None  # a chunk that arrived (and was offered to the executor)
    sent: dict[str, Any] | None = None  # the policy input of a request sent at this step
    sent_z_mod: int | None = None  # the z_mod that request carried
    failure: str = ""  # why the policy did not answer, if it did not
    events: list[Event] = field(default_factory=list)  # of the arrival


class PolicyChannel:
    """One episode's requests to its policy, and what became of them."""

    def __init__(self, policy: PolicyFace, executor: Executor, safety: LoopSafety, *,
                 prompt: str, episode_seed: int, control_dt: float, delay_s: float,
                 realtime: bool, beside: bool = False) -> None:
        self.policy, self.executor, self.safety = policy, executor, safety
        self.prompt, self.episode_seed = prompt, episode_seed
        self.pending_since: float | None = None  # robot time of the request in flight
        self._step = 0
        self._down = False  # no answer since the last failure: that outage was reported
        self.await_drawn = False  # ask only with the frames drawn (see _frames_drawn)
        self._waiting_since: int | None = None
        self.inference: Inference = (
            ThreadedInference(policy, control_dt, step_clock=lambda: self._step)
            if realtime
            else SimulatedInference(policy, control_dt, delay_s, beside=beside)
        )

    def receive(self, step: int, t: float) -> Exchange:
        """A chunk whose time has come, past safety's check and into the executor; or
        the failure of the request in flight."""
        self._step = step
        x = Exchange()
        chunk, x.failure = self._poll(step)
        if x.failure:
            self.executor.cancel_request()
            self.pending_since = None
        if chunk is not None:
            x.events += self._answered(chunk, t, x)
        return x

    def may_ask(self, step: int, obs: Observation | None = None) -> bool:
        """Whether `ask` may send this step's frames (asked before safety has looked at
        them, so that every frame a policy is given has had its content checked)."""
        if self.inference.in_flight:
            return False
        if not (self.executor.holding or self.executor.wants_chunk(step)):  # holding: a probe
            return False
        return self._frames_drawn(step, obs)

    def wants_within(self, step: int, steps: int) -> bool:
        """Whether the executor will want a chunk at `step` or in the `steps` after it, as
        its schedule says now (no request in flight, no hold): a request's frames are due."""
        ex = self.executor
        if self.inference.in_flight or ex.holding:
            return False
        return any(ex.wants_chunk(step + k) for k in range(steps + 1))

    def ask(self, x: Exchange, step: int, t: float, obs: Observation, z_mod: int,
            verdict: SafetyVerdict) -> list[Event]:
        """Send a request when the executor wants a chunk (or safety probes a failed
        policy) and none is in flight; fills in `x` and returns the events it caused."""
        events: list[Event] = []
        wanted = verdict.probe_policy or (not verdict.hold and self.executor.wants_chunk(step))
        if (wanted and not self.inference.in_flight and not verdict.abort and not x.failure
                and self._frames_drawn(step, obs)):
            events += self._send(x, step, t, obs, z_mod, verdict.depth_cams if z_mod else [])
        if x.failure and not self._down:  # once per outage, not every step of it
            events.append(Event(t, POLICY_UNAVAILABLE, x.failure))
        self._down = self._down or bool(x.failure)
        return events

    def close(self) -> None:
        self.inference.close()

    def _frames_drawn(self, step: int, obs: Observation | None) -> bool:
        """`await_drawn` (the twin draws its cameras beside the loop, on the frame plan):
        whether the policy's newest frames are drawn; a request waits for them (the plan
        draws the first capture once a request is wanted), at most MAX_FRAME_WAIT_STEPS
        (in a hold, for the frames the monitors have drawn), rather than draw on the
        loop's thread. Otherwise always."""
        if not self.await_drawn or obs is None:
            return True
        cams = tuple(self.policy.cameras) or tuple(obs.cams)
        if all(obs.cams[c].made("rgb") for c in cams if c in obs.cams):
            self._waiting_since = None
            return True
        if self._waiting_since is None:
            self._waiting_since = step
        if self.executor.holding or step - self._waiting_since < MAX_FRAME_WAIT_STEPS:
            return False  # a hold waits for the monitors' drawn frames (10 Hz), not the loop
        self._waiting_since = step  # waited long enough: this once, the loop draws them
        return True

    def _send(self, x: Exchange, step: int, t: float, obs: Observation, z_mod: int,
              depth_cams: list[str]) -> list[Event]:
        pin = self._input(obs, depth_cams)
        if pin is None:  # a camera has no frame yet: ask next step; the monitors judge it
            return []
        x.sent, x.sent_z_mod = pin, z_mod if pin["depth"] else 0  # no depth frame: RGB only
        guide = self.executor.begin_request(step, self.inference.delay_steps())
        req = Request(step, pin, x.sent_z_mod, call_seed(self.episode_seed, step),
                      guide if self.policy.supports_guidance else None)
        x.failure = self._submit(req)
        if x.failure:
            self.executor.cancel_request()
            return []
        self.pending_since = t
        if x.chunk is None:  # a zero-delay chunk is usable at once
            chunk, _ = self._poll(step)
            if chunk is not None:
                return self._answered(chunk, t, x)
        return []

    def _answered(self, chunk: ChunkEvent, t: float, x: Exchange) -> list[Event]:
        """A chunk reaches the executor only past safety's check (NaN/Inf: hold)."""
        x.chunk, self.pending_since, self._down = chunk, None, False
        ok, events = self.safety.accept_chunk(chunk, t)
        if ok and self.executor.add_chunk(chunk.actions, chunk.obs_step, chunk.usable_step):
            self.safety.chunk_started()
        elif not ok:
            self.executor.cancel_request()
        return events

    def _input(self, obs: Observation, depth_cams: list[str]) -> dict[str, Any] | None:
        """The observation as this policy takes it; None while one of its cameras has no
        frame (asking would be refused, or crash it)."""
        raw = obs.policy_input(self.prompt, with_depth=bool(depth_cams),
                               cameras=tuple(self.policy.cameras) or None, depth_cams=depth_cams)
        pin = policy_observation(raw, self.policy.image_size, tuple(self.policy.cameras))
        missing = any(c not in pin["images"] for c in self.policy.cameras)
        return None if missing else pin

    def _submit(self, req: Request) -> str:
        try:
            self.inference.submit(req)
        except NOT_ANSWERED as e:
            return f"{type(e).__name__}: {e}"
        return ""

    def _poll(self, step: int) -> tuple[ChunkEvent | None, str]:
        try:
            return self.inference.poll(step), ""
        except NOT_ANSWERED as e:
            return None, f"{type(e).__name__}: {e}"
