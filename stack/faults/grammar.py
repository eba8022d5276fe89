"""Fault specs (`--fault SPEC`): the grammar, parsed into `Fault`s, and where they go.

    rgb:CAM:FAULT[=VALUE]@WHEN      CAM: cam_high | cam_left_wrist | cam_right_wrist | *
    depth:CAM:FAULT[=VALUE]@WHEN
    policy:FAULT[=VALUE]@WHEN
    link:drop@WHEN
    joints:JOINT:spike=RAD@WHEN     JOINT: 0..13 | a joint name (left_elbow, ...) | *
    WHEN: START | START-END         seconds on the robot clock

`@START` alone means "from then on" (for the one-shot faults `stall` and `spike`: once,
at the first chance from START on); `@START-END` confines a fault to that window.
This module is the grammar only, at the bottom of the room; the injectors
(stack/faults/camera.py, stack/faults/wrappers.py) and the plan that hands them out
(stack/faults/plan.py) sit above it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from robots.aloha.description import CAMERAS, JOINT_NAMES
from stack.errors import UserError

GRAMMAR = ("rgb|depth:CAM:FAULT[=VALUE]@START[-END], policy:FAULT[=VALUE]@..., link:drop@..., "
           "joints:JOINT:spike=RAD@...")


@dataclass(frozen=True)
class Kind:
    value: str  # "none", "required" or "optional"
    default: float | None = None
    fraction: bool = False  # the value must lie in (0, 1]
    signed: bool = False  # any nonzero value (else it must be > 0)
    help: str = ""


_CAMERA_COMMON = {
    "drop": Kind("none", help="no frames arrive (the newest stays the one before)"),
    "freeze": Kind("none", help="the same image keeps arriving with new stamps"),
    "delay": Kind("required", help="frames arrive VALUE s late, with their own old stamps"),
    "flicker": Kind("optional", 0.1, help="empty frames in alternate periods of VALUE s"),
}
KINDS: dict[str, dict[str, Kind]] = {
    "rgb": {**_CAMERA_COMMON, "black": Kind("none", help="all-black frames (lens cap, exposure)")},
    "depth": {
        **_CAMERA_COMMON,
        "noise": Kind("required", help="additive Gaussian depth noise, sigma VALUE m"),
        "holes": Kind("optional", 0.8, fraction=True, help="zeroed patches covering VALUE"),
        "nan": Kind("optional", 1.0, fraction=True, help="NaN on a share VALUE of pixels"),
        "range": Kind("optional", 1000.0, help="readings x VALUE (wrong unit): out of range"),
    },
    "policy": {
        "stall": Kind("required", help="one request takes VALUE s longer (once)"),
        "slow": Kind("required", help="every request takes VALUE s longer"),
        "nan": Kind("none", help="chunks of NaN actions"),
    },
    "link": {"drop": Kind("none", help="no readings arrive, commands are lost")},
    "joints": {"spike": Kind("required", signed=True, help="a reading off by VALUE rad")},
}
ONE_SHOT = {("policy", "stall"), ("joints", "spike")}


@dataclass(frozen=True)
class Fault:
    spec: str  # the text it was parsed from
    domain: str  # rgb, depth, policy, link, joints
    target: str | None  # camera or "*" (rgb, depth); joint name or "*" (joints); else None
    kind: str
    value: float | None
    start: float  # robot clock (s)
    end: float = math.inf

    def active(self, t: float) -> bool:
        return self.start <= t < self.end

    @property
    def one_shot(self) -> bool:
        """A stall happens once; a spike once, or on every reading of its window."""
        return (self.domain, self.kind) in ONE_SHOT and (self.kind == "stall"
                                                         or math.isinf(self.end))


def _bad(spec: str, problem: str) -> UserError:
    return UserError(f"fault spec '{spec}': {problem}; write {GRAMMAR}")


def _number(spec: str, text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise _bad(spec, f"{what} '{text}' is not a number") from None
    if not math.isfinite(v):
        raise _bad(spec, f"{what} '{text}' must be finite")
    return v


def _when(spec: str, text: str) -> tuple[float, float]:
    if not text:
        raise _bad(spec, "missing the time after '@'")
    start_text, dash, end_text = _split_range(text)
    start = _number(spec, start_text, "start time")
    end = _number(spec, end_text, "end time") if dash else math.inf
    if start < 0:
        raise _bad(spec, f"start time {start:g} must be >= 0")
    if end <= start:
        raise _bad(spec, f"end time {end:g} must be after the start time {start:g}")
    return start, end


def _split_range(text: str) -> tuple[str, str, str]:
    """START[-END] at the dash between the two numbers: not a leading sign (a negative
    start gets its own message) nor an exponent's sign (1e-3)."""
    for i in range(1, len(text)):
        if text[i] == "-" and text[i - 1] not in "eE":
            return text[:i], "-", text[i + 1 :]
    return text, "", ""


def parse_fault(spec: str, cameras: Sequence[str] = CAMERAS) -> Fault:
    """One spec -> a Fault; a malformed spec is a one-line UserError showing the grammar."""
    text = spec.strip()
    what, at, when = text.rpartition("@")
    if not at:
        raise _bad(spec, "missing '@' and the time the fault starts")
    start, end = _when(spec, when)
    parts = what.split(":")
    domain = parts[0]
    if domain not in KINDS:
        raise _bad(spec, f"unknown target '{domain}' (one of {', '.join(KINDS)})")
    targeted = domain in ("rgb", "depth", "joints")
    if len(parts) != (3 if targeted else 2) or not all(parts):
        form = f"{domain}:{'CAM' if domain != 'joints' else 'JOINT'}:FAULT" if targeted \
            else f"{domain}:FAULT"
        raise _bad(spec, f"'{what}' should read {form}[=VALUE]")
    target = parts[1] if targeted else None
    if domain in ("rgb", "depth") and target != "*" and target not in cameras:
        raise _bad(spec, f"unknown camera '{target}' (one of {', '.join(cameras)}, *)")
    if domain == "joints":
        target = _joint(spec, target)
    name, eq, raw = parts[-1].partition("=")
    kinds = KINDS[domain]
    if name not in kinds:
        raise _bad(spec, f"unknown {domain} fault '{name}' (one of {', '.join(kinds)})")
    k = kinds[name]
    value = None
    if eq:
        if k.value == "none":
            raise _bad(spec, f"{domain} fault '{name}' takes no value")
        value = _number(spec, raw, f"{name} value")
        if (value == 0 if k.signed else value <= 0) or (k.fraction and value > 1):
            limit = "in (0, 1]" if k.fraction else "nonzero" if k.signed else "> 0"
            raise _bad(spec, f"{name} value {value:g} must be {limit}")
    elif k.value == "required":
        raise _bad(spec, f"{domain} fault '{name}' needs a value, {name}=VALUE: {k.help}")
    else:
        value = k.default
    return Fault(spec=text, domain=domain, target=target, kind=name, value=value,
                 start=start, end=end)


def _joint(spec: str, target: str) -> str:
    if target == "*" or target in JOINT_NAMES:
        return target
    if target.isascii() and target.isdigit() and int(target) < len(JOINT_NAMES):
        return JOINT_NAMES[int(target)]
    raise _bad(spec, f"unknown joint '{target}' (0..13, a name such as left_elbow, or *)")


def parse_faults(specs: Sequence[str], cameras: Sequence[str] = CAMERAS) -> list[Fault]:
    return [parse_fault(s, cameras) for s in specs]


def describe(fault: Fault) -> str:
    """A fault in words, for reports and `--help`."""
    help_ = KINDS[fault.domain][fault.kind].help.replace("VALUE", f"{fault.value:g}"
                                                        if fault.value is not None else "")
    where = f"{fault.domain} {fault.target}" if fault.target else fault.domain
    span = f"from {fault.start:g} s" if math.isinf(fault.end) else \
        f"{fault.start:g}-{fault.end:g} s"
    return f"{where}: {help_}, {span}"
