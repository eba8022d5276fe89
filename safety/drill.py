"""Judging a fault drill: what was expected against what an episode's summary shows.

A drill is fault specs, the reactions expected (an event kind, and the window after
the fault began, or ended, in which it must come), the kinds that must not happen, exact
counts of kinds, how the episode must end, and bounds that hold for every drill: no
NaN, out-of-range or too-fast command reached the robot, and no alarm before the first
fault (a false alarm in a healthy stretch is a failure too). Running the episode is the
stack's business; this only reads its `summary.json` (`safety_events`, `end_reason`,
the command audit).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from safety import events as ev

# Kinds that mean "something is wrong": none may come before the first fault starts.
ALARMS = frozenset({
    ev.Z_MOD_OFF, ev.RGB_STALE, ev.RGB_FROZEN, ev.RGB_DROPOUT, ev.RGB_INVALID,
    ev.DEPTH_INVALID, ev.JOINTS_IMPLAUSIBLE, ev.LINK_LOST, ev.WATCHDOG, ev.POLICY_NAN,
    ev.SAFE_HOLD, ev.ABORT, ev.GUARD_NAN,
})


@dataclass(frozen=True)
class Reaction:
    kind: str  # the event kind that must happen (safety/events.py)
    within_s: float  # at most this long after the reference time
    detail: str = ""  # text the event's detail must contain ("" = any)
    after: str = ""  # measure from the first event of this kind instead of the fault
    not_before_s: float = 0.0  # and at least this long after it (hysteresis, abort limits)
    since_t: float | None = None  # measure from this robot time (a fault's end) instead


@dataclass(frozen=True)
class Drill:
    name: str
    faults: tuple[str, ...]
    fault_start: float  # when the (first) fault begins, robot clock (s)
    expect: tuple[Reaction, ...] = ()
    forbid: tuple[str, ...] = ()  # kinds that must not happen at all
    counts: tuple[tuple[str, int], ...] = ()  # kinds that must happen exactly n times
    summary: tuple[tuple[str, Any], ...] = ()  # summary fields that must equal a value
    outcome: Literal["continues", "aborts"] = "continues"
    about: str = ""


@dataclass
class DrillResult:
    name: str
    passed: bool
    expected: str
    measured: dict[str, Any] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)


def _key(r: Reaction) -> str:
    """The measured field for a reaction: `<kind>_ms` (after the fault) or `..._after_X`."""
    if r.after:
        return f"{r.kind}_ms_after_{r.after}"
    return f"{r.kind}_ms" + (f"_after_{r.since_t:g}s" if r.since_t is not None else "")


def _window(r: Reaction) -> str:
    ref = r.after or (f"t = {r.since_t:g} s" if r.since_t is not None else "the fault")
    span = (f"{r.not_before_s * 1000:.0f}-{r.within_s * 1000:.0f} ms" if r.not_before_s
            else f"{r.within_s * 1000:.0f} ms")
    return f"{r.kind} within {span} of {ref}" if r.not_before_s or r.after or \
        r.since_t is not None else f"{r.kind} within {span}"


def expected_text(d: Drill) -> str:
    parts = [_window(r) for r in d.expect]
    parts += [f"no {k}" for k in d.forbid]
    parts += [f"{n} x {k}" for k, n in d.counts]
    parts += [f"{k} = {v}" for k, v in d.summary]
    parts.append("episode continues" if d.outcome == "continues" else "episode aborts")
    parts.append("no alarm before the fault, no NaN, out-of-range or too-fast command")
    return ", ".join(parts)


def judge(d: Drill, summary: Mapping[str, Any]) -> DrillResult:
    events: Sequence[Mapping[str, Any]] = summary.get("safety_events") or []
    measured: dict[str, Any] = {}
    failures: list[str] = []
    for r in d.expect:
        _react(d, r, events, measured, failures)
    for k in d.forbid:
        n = sum(e["kind"] == k for e in events)
        if n:
            failures.append(f"{n} {k} event(s), expected none")
    for k, want in d.counts:
        n = sum(e["kind"] == k for e in events)
        measured[f"{k}_count"] = n
        if n != want:
            failures.append(f"{n} {k} event(s), expected exactly {want}")
    for k, want in d.summary:
        got = summary.get(k)
        measured[k] = got
        if got != want:
            failures.append(f"{k} = {got}, expected {want}")
    early = [e for e in events if e["kind"] in ALARMS and e["t"] < d.fault_start - 1e-9]
    measured["false_alarms"] = len(early)
    if early:
        e = early[0]
        failures.append(f"{len(early)} alarm(s) before the fault at {d.fault_start:g} s, "
                        f"first {e['kind']} at {e['t']:g} s ({e.get('detail', '')})")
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
    _effects(summary, events, measured, failures)
    return DrillResult(d.name, not failures, expected_text(d), measured, failures)


AT_REST_AFTER_S = 0.5  # a hold this long has brought the arms to rest
AT_REST_SPEED = 0.05  # rad/s: the arms' commanded speed that counts as at rest


def _effects(summary: Mapping[str, Any], events: Sequence[Mapping[str, Any]],
             measured: dict[str, Any], failures: list[str]) -> None:
    """What every drill checks beyond the events: the policy got no depth (nor routed to a
    depth expert) while z_mod was 0, an abort stopped the episode, and the robot was held
    when a safe_hold was announced, let go at each resume, and came to rest in a long hold."""
    for key in ("depth_requests_while_off", "modality_routing_without_depth"):
        n = summary.get(key, 0)
        measured[key] = n
        if n:
            failures.append(f"{key} = {n}, expected 0 (z_mod = 0 keeps depth from the policy)")
    steps, end = summary.get("steps") or 0, float(summary.get("sim_time_s") or 0.0)
    dt = end / steps if steps else 0.0
    aborts = [e["t"] for e in events if e["kind"] == "abort"]
    if aborts and steps and end > aborts[0] + 2 * dt + 1e-6:
        failures.append(f"aborted at {aborts[0]:g} s but ran on to {end:g} s")
    if "holds" not in summary:  # a summary from before the run loop recorded them
        return
    holds = list(summary["holds"])
    measured["holds"] = len(holds)

    def near(t: float, ts: list) -> bool:
        return any(x is not None and abs(x - t) <= dt + 1e-6 for x in ts)

    for kind, edge in (("safe_hold", "start"), ("resume", "end")):
        for e in events:
            if e["kind"] == kind and not near(e["t"], [h[edge] for h in holds]):
                failures.append(f"{kind} at {e['t']:g} s, but " + (
                    "the robot was not held then" if kind == "safe_hold" else
                    "no hold of the robot ended then"))
    for h in holds:
        length = (end if h["end"] is None else h["end"]) - h["start"]
        if length >= AT_REST_AFTER_S and h["end_speed"] > AT_REST_SPEED:
            failures.append(f"held {length:.2f} s from {h['start']:g} s and still moving at "
                            f"{h['end_speed']:.3f} rad/s")


def _react(d: Drill, r: Reaction, events: Sequence[Mapping[str, Any]],
           measured: dict[str, Any], failures: list[str]) -> None:
    key = _key(r)
    t0 = d.fault_start if r.since_t is None else r.since_t
    since = (f"the fault at {t0:g} s" if r.since_t is None
             else f"the fault's end at {t0:g} s")
    if r.after:
        ref = _first(events, r.after, t0)
        if ref is None:
            measured[key] = None
            failures.append(f"no {r.after} event to time {r.kind} from")
            return
        t0, since = ref["t"], f"{r.after} at {ref['t']:g} s"
    hit = _first(events, r.kind, t0, r.detail)
    if hit is None:
        measured[key] = None
        what = f"{r.kind} ({r.detail})" if r.detail else r.kind
        failures.append(f"no {what} event after {since}")
        return
    late = hit["t"] - t0
    measured[key] = round(late * 1000, 1)
    if late > r.within_s + 1e-9:
        failures.append(f"{r.kind} came {late * 1000:.0f} ms after {since} "
                        f"(bound {r.within_s * 1000:.0f} ms)")
    elif late < r.not_before_s - 1e-9:
        failures.append(f"{r.kind} came {late * 1000:.0f} ms after {since}, sooner than "
                        f"{r.not_before_s * 1000:.0f} ms")


def _first(events: Sequence[Mapping[str, Any]], kind: str, t0: float,
           detail: str = "") -> Mapping[str, Any] | None:
    return next((e for e in events if e["kind"] == kind and e["t"] >= t0 - 1e-9
                 and detail in e.get("detail", "")), None)
