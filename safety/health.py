"""A stream's health: a state, a score in [0, 1] and the reason, graded from checks.

Each monitor measures a few things per step (age of the newest frame, share of valid
depth pixels, ...). Every measure has an "ok" bound and a "failed" bound: at or on the
good side of "ok" it scores 1, at or past "failed" 0, linearly in between (degraded).
The stream takes the worst of its checks, so its reason always names what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

State = Literal["ok", "degraded", "failed"]
_RANK = {"ok": 0, "degraded": 1, "failed": 2}


@dataclass(frozen=True)
class HealthState:
    state: State
    score: float  # 1 healthy ... 0 unusable
    reason: str = ""  # what is wrong, with the measure and its bound ("" when ok)
    cause: str = ""  # a short tag of what failed: stale, frozen, dropout, blank, invalid, ...

    @property
    def ok(self) -> bool:
        return self.state == "ok"

    @property
    def failed(self) -> bool:
        return self.state == "failed"

    def as_dict(self) -> dict:
        return {"state": self.state, "score": round(self.score, 4), "reason": self.reason}


OK = HealthState("ok", 1.0)
# A stamp later than now by more than this is a broken clock, not a fast sensor (s).
FUTURE_TOLERANCE_S = 0.05


def failed(cause: str, reason: str) -> HealthState:
    return HealthState("failed", 0.0, reason, cause)


def check(
    cause: str, what: str, value: float, ok: float, fail: float, unit: str = ""
) -> HealthState:
    """Grade `value` between its ok and failed bounds (either direction)."""
    span = fail - ok
    badness = (value - ok) / span if span else float(value != ok)
    if badness <= 0:
        return OK
    bound = f"limit {fail:g}{unit}" if badness >= 1 else f"ok below {ok:g}{unit}"
    if span < 0:
        bound = bound.replace("below", "above")
    reason = f"{what} {value:.3g}{unit} ({bound})"
    if badness >= 1:
        return HealthState("failed", 0.0, reason, cause)
    return HealthState("degraded", 1.0 - badness, reason, cause)


def worst(*states: HealthState) -> HealthState:
    """The worst state; among equals the lowest score (its reason is the one to show)."""
    return max(states, key=lambda s: (_RANK[s.state], -s.score)) if states else OK
