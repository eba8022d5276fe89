"""The reaction state machine: when to stop in a safe hold, resume, abort or e-stop.

Modes (one per step):

    run ──cause──▶ hold ──all causes cleared for resume_after_s──▶ run (resumed)
                    │
                    └──held past abort_after_s, a cause still active──▶ abort (final)
    any ──estop()──▶ estop (latched until clear_estop(): then hold, then resume)

Causes of a hold, each cleared by evidence of recovery, never by a timer alone:
- `rgb:{cam}`: an RGB stream the policy needs is failed (cleared when it is ok),
- `joints`: joint readings implausible (cleared when they are ok),
- `link`: the robot link is lost (cleared when it is ok),
- `watchdog`: the running chunk has run out and no new one has arrived (the policy
  stalled past what was left of its chunk; cleared when a valid chunk arrives),
- `policy_nan`: a chunk with NaN/Inf was rejected (cleared by a valid chunk).
In a hold the executor decelerates to rest through ruckig and keeps the grippers as
they are; the supervisor only decides. While a policy cause is active the loop keeps
asking for chunks (`probe_policy`), since only a good chunk can clear it. On resume
(`resumed`) the loop drops the old chunk (it predates the hold) and asks for a fresh
one; until one arrives the robot rests and the watchdog is disarmed, as at the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from safety import events as ev
from safety.chunks import chunk_problem
from safety.config import SupervisorConfig
from safety.health import HealthState

Mode = Literal["run", "hold", "abort", "estop"]
POLICY_CAUSES = ("watchdog", "policy_nan")


@dataclass(frozen=True)
class ChunkStatus:
    """What the loop knows about its chunks at this step (after this step's poll)."""

    steps_left: int | None = None  # targets of the running chunk from this step on; None: none yet
    pending_since: float | None = None  # robot time of the outstanding request; None: none


@dataclass
class ChunkCheck:
    ok: bool  # False: the chunk must not be executed
    events: list[ev.Event] = field(default_factory=list)


@dataclass
class Decision:
    mode: Mode
    causes: dict[str, str] = field(default_factory=dict)  # active hold causes -> why
    events: list[ev.Event] = field(default_factory=list)
    resumed: bool = False  # the hold ended now: drop the old chunk, ask for a fresh one
    probe_policy: bool = False  # in a hold for a policy cause: keep asking for chunks
    abort_reason: str = ""

    @property
    def hold(self) -> bool:
        """The robot must not follow the policy (hold, abort and e-stop alike)."""
        return self.mode != "run"


class Supervisor:
    def __init__(self, cfg: SupervisorConfig) -> None:
        self.cfg = cfg
        self.mode: Mode = "run"
        self.causes: dict[str, str] = {}
        self.abort_reason = ""
        self._hold_since = math.nan
        self._clear_since = math.nan  # all causes cleared since
        self._awaiting_since: float | None = None  # waiting for a first/fresh chunk
        self._armed = False  # the watchdog watches a running chunk

    # -- inputs between steps -------------------------------------------------------
    def check_chunk(self, t: float, actions: np.ndarray) -> ChunkCheck:
        """Accept a new chunk, or reject it (NaN/Inf, malformed) and hold at once."""
        problem = chunk_problem(actions)
        if not problem:
            self._awaiting_since = None
            self._armed = True
            for c in POLICY_CAUSES:
                self.causes.pop(c, None)
            return ChunkCheck(True)
        why = f"{problem}: rejected"
        out = [ev.Event(t, ev.POLICY_NAN, why)]
        self._add_cause(t, "policy_nan", why, out)
        return ChunkCheck(False, out)

    def estop(self, t: float, reason: str = "e-stop pressed") -> list[ev.Event]:
        """Latches: the robot holds until an operator calls clear_estop()."""
        if self.mode == "estop":
            return []
        self.mode = "estop"
        return [ev.Event(t, ev.ESTOP, reason)]

    def clear_estop(self, t: float) -> list[ev.Event]:
        """An operator's reset: the robot stays in a hold until the resume window passes."""
        if self.mode != "estop":
            return []
        self.mode = "hold"
        self._hold_since, self._clear_since = t, math.nan
        return [ev.Event(t, ev.ESTOP_CLEARED, "e-stop released: holding")]

    # -- every step -------------------------------------------------------------------
    def step(
        self, t: float, rgb: dict[str, HealthState], joints: HealthState, link: HealthState,
        chunk: ChunkStatus,
    ) -> Decision:
        out: list[ev.Event] = []
        if self.mode in ("abort", "estop"):
            return self._decision(out)
        if self._awaiting_since is None and not self._armed:
            self._awaiting_since = t  # the episode's start: waiting for the first chunk
        sensed = {f"rgb:{c}": s for c, s in rgb.items()}
        sensed.update(joints=joints, link=link)
        for name, s in sensed.items():
            if s.failed:
                self._add_cause(t, name, s.reason, out)
            elif s.ok:
                self.causes.pop(name, None)
        self._watch(t, chunk, out)
        resumed = False
        if self.mode == "hold":
            if self.causes:
                self._clear_since = math.nan
            elif math.isnan(self._clear_since):
                self._clear_since = t
            if not self.causes and t - self._clear_since >= self.cfg.resume_after_s - 1e-9:
                held = t - self._hold_since
                self.mode, resumed = "run", True
                self._armed, self._awaiting_since = False, t
                out.append(ev.Event(t, ev.RESUME, f"healthy for {self.cfg.resume_after_s:g} s "
                                    f"after a {held:.2f} s hold: asking for a fresh chunk"))
            elif self.causes and t - self._hold_since > self.cfg.abort_after_s:
                # (Recovering when the limit passes: the resume window may finish.)
                why = "; ".join(f"{k}: {v}" for k, v in self.causes.items())
                self._abort(t, f"safe hold for {t - self._hold_since:.2f} s without recovery "
                            f"(limit {self.cfg.abort_after_s:g} s): {why}", out)
        if self.mode == "run" and self._awaiting_since is not None:
            waited = t - self._awaiting_since
            if waited > self.cfg.first_chunk_timeout_s:
                self._abort(t, f"no valid chunk from the policy within {waited:.2f} s "
                            f"(limit {self.cfg.first_chunk_timeout_s:g} s)", out)
        return self._decision(out, resumed)

    # -- internals ----------------------------------------------------------------
    def _watch(self, t: float, chunk: ChunkStatus, out: list[ev.Event]) -> None:
        if self.mode != "run" or not self._armed or chunk.steps_left is None:
            return
        if chunk.steps_left <= self.cfg.watchdog_margin_steps and "watchdog" not in self.causes:
            if chunk.pending_since is None:
                why = f"chunk has {chunk.steps_left} steps left and no request is pending"
            else:
                why = (f"chunk has {chunk.steps_left} steps left and the request is pending "
                       f"for {t - chunk.pending_since:.2f} s")
            out.append(ev.Event(t, ev.WATCHDOG, why))
            self._add_cause(t, "watchdog", why, out)

    def _add_cause(self, t: float, name: str, why: str, out: list[ev.Event]) -> None:
        """A new cause; the first one starts the hold at once (this very step)."""
        self.causes.setdefault(name, why)
        if self.mode == "run":
            self.mode, self._hold_since, self._clear_since = "hold", t, math.nan
            out.append(ev.Event(t, ev.SAFE_HOLD, f"{name}: {why}"))

    def _abort(self, t: float, reason: str, out: list[ev.Event]) -> None:
        self.mode, self.abort_reason = "abort", reason
        out.append(ev.Event(t, ev.ABORT, reason))

    def _decision(self, events: list[ev.Event], resumed: bool = False) -> Decision:
        probe = self.mode == "hold" and any(c in self.causes for c in POLICY_CAUSES)
        return Decision(self.mode, dict(self.causes), events, resumed, probe, self.abort_reason)
