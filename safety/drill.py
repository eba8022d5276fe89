"""Judging a fault drill: what was expected against what an episode's summary shows.

A drill is fault specs, the reactions expected (an event kind, and the bound on how
long after the fault began it may come), the kinds that must not happen, how the
episode must end, and one bound that holds for every drill: no NaN, out-of-range or
too-fast command reached the robot. Running the episode is the stack's business;
this only reads its `summary.json` (`safety_events`, `end_reason`, the command audit).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal


@dataclass(frozen=True)
class Reaction:
    kind: str  # the event kind that must happen (safety/events.py)
    within_s: float  # at most this long after the fault began (or after `after`)
    detail: str = ""  # text the event's detail must contain ("" = any)
    after: str = ""  # measure from the first event of this kind instead of the fault


@dataclass(frozen=True)
class Drill:
    name: str
    faults: tuple[str, ...]
    fault_start: float  # when the (first) fault begins, robot clock (s)
    expect: tuple[Reaction, ...] = ()
    forbid: tuple[str, ...] = ()  # kinds that must not happen at all
    outcome: Literal["continues", "aborts"] = "continues"
    about: str = ""


@dataclass
class DrillResult:
    name: str
    passed: bool
    expected: str
    measured: dict[str, Any] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)


def expected_text(d: Drill) -> str:
    parts = [f"{r.kind} within {r.within_s * 1000:.0f} ms" + (f" of {r.after}" if r.after else "")
             for r in d.expect]
    parts += [f"no {k}" for k in d.forbid]
    parts.append("episode continues" if d.outcome == "continues" else "episode aborts")
    parts.append("no NaN, out-of-range or too-fast command")
    return ", ".join(parts)


def judge(d: Drill, summary: Mapping[str, Any]) -> DrillResult:
    events: Sequence[Mapping[str, Any]] = summary.get("safety_events") or []
    measured: dict[str, Any] = {}
    failures: list[str] = []
    for r in d.expect:
        key = f"{r.kind}_ms" + (f"_after_{r.after}" if r.after else "")
        t0, since = d.fault_start, f"the fault at {d.fault_start:g} s"
        if r.after:
            ref = _first(events, r.after, d.fault_start)
            if ref is None:
                measured[key] = None
                failures.append(f"no {r.after} event to time {r.kind} from")
                continue
            t0, since = ref["t"], f"{r.after} at {ref['t']:g} s"
        hit = _first(events, r.kind, t0, r.detail)
        if hit is None:
            measured[key] = None
            failures.append(f"no {r.kind} event after {since}")
            continue
        late = hit["t"] - t0
        measured[key] = round(late * 1000, 1)
        if late > r.within_s + 1e-9:
            failures.append(f"{r.kind} came {late * 1000:.0f} ms after {since} "
                            f"(bound {r.within_s * 1000:.0f} ms)")
    for k in d.forbid:
        n = sum(e["kind"] == k for e in events)
        if n:
            failures.append(f"{n} {k} event(s), expected none")
    aborted = str(summary.get("end_reason", "")).startswith("aborted")
    measured["end_reason"] = summary.get("end_reason", "")
    if aborted != (d.outcome == "aborts"):
        failures.append(f"episode ended '{summary.get('end_reason', '')}', expected it to "
                        f"{'abort' if d.outcome == 'aborts' else 'continue'}")
    for key, limit in (("limit_violations", 0), ("non_finite_commands", 0)):
        n = summary.get(key)
        measured[key] = n
        if n is None or n > limit:
            failures.append(f"{key} = {n}, expected {limit}")
    speed = summary.get("max_speed_ratio")
    measured["max_speed_ratio"] = speed
    if speed is None or speed > 1.0 + 1e-6:
        failures.append(f"max_speed_ratio = {speed}: a command beyond the velocity limit")
    return DrillResult(d.name, not failures, expected_text(d), measured, failures)


def _first(events: Sequence[Mapping[str, Any]], kind: str, t0: float,
           detail: str = "") -> Mapping[str, Any] | None:
    return next((e for e in events if e["kind"] == kind and e["t"] >= t0 - 1e-9
                 and detail in e.get("detail", "")), None)
