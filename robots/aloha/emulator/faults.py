"""Wire faults on a schedule: `stack emulate --fault SPEC`, timed from the first command.

Grammar (seconds since the stack's first Sync Write of goal positions, i.e. its first
command: connecting and loading a policy take a while; `@a-b` a window, `@a` from a on):
  bus:ARM:drop=P@a-b        instruction packets lost with probability P (a packet storm)
  bus:ARM:corrupt=P@a-b     status packets with a flipped byte, probability P
  bus:ARM:unplug@a-b        the adapter unplugged, plugged back at b
  servo:ARM:ID:silent@a-b   servo ID stops answering
  servo:ARM:ID:overload@a   servo ID shuts down in overload (a reboot clears it)
ARM: follower_left, follower_right, leader_left, leader_right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robots.aloha.drivers.control_table import HW_OVERLOAD
from robots.aloha.emulator.wire import PtyBus

KINDS = {"bus": ("drop", "corrupt", "unplug"), "servo": ("silent", "overload")}


@dataclass
class WireFault:
    spec: str
    arm: str
    what: str
    value: float
    start: float
    end: float  # inf: never cleared (an overload is cleared by a reboot, not by time)
    servo: int | None = None
    active: bool = False


def parse_fault(spec: str, arms: tuple[str, ...]) -> WireFault:
    """One spec, or ValueError naming what is wrong with it."""
    body, at, when = spec.partition("@")
    parts = body.split(":")
    if not at or parts[0] not in KINDS or len(parts) != (3 if parts[0] == "bus" else 4):
        raise ValueError(f"fault '{spec}': write bus:ARM:drop=P@a-b, bus:ARM:unplug@a-b or "
                         "servo:ARM:ID:silent@a-b (see `stack emulate --help`)")
    if parts[1] not in arms:
        raise ValueError(f"fault '{spec}': unknown arm '{parts[1]}' (arms: {', '.join(arms)})")
    what, _, value = parts[-1].partition("=")
    if what not in KINDS[parts[0]]:
        raise ValueError(f"fault '{spec}': unknown fault '{what}' for a {parts[0]} "
                         f"({', '.join(KINDS[parts[0]])})")
    try:
        p = float(value) if value else 1.0
        a, dash, b = when.partition("-")
        start, end = float(a), float(b) if dash else math.inf
        servo = int(parts[2]) if parts[0] == "servo" else None
    except ValueError:
        raise ValueError(f"fault '{spec}': a number is malformed") from None
    if not (0.0 <= p <= 1.0 and 0.0 <= start < end):
        raise ValueError(f"fault '{spec}': probability in [0, 1] and 0 <= start < end")
    return WireFault(spec, parts[1], what, p, start, end, servo)


class FaultPlan:
    def __init__(self, faults: list[WireFault], buses: dict[str, PtyBus]):
        self.faults, self.buses = faults, buses
        for f in faults:
            if f.servo is not None and f.servo not in buses[f.arm].servos:
                raise ValueError(f"fault '{f.spec}': {f.arm} has no servo {f.servo} "
                                 f"(ids {sorted(buses[f.arm].servos)})")

    def update(self, t: float) -> list[str]:
        """Start and clear faults for time t; what changed, one line each."""
        out = []
        for f in self.faults:
            due = f.start <= t < f.end
            if due != f.active:
                f.active = due
                self._apply(f, due)
                out.append(f"{'start' if due else 'clear'} {f.spec}")
        return out

    def _apply(self, f: WireFault, on: bool) -> None:
        bus = self.buses[f.arm]
        if f.what == "drop":
            bus.faults.drop = f.value if on else 0.0
        elif f.what == "corrupt":
            bus.faults.corrupt = f.value if on else 0.0
        elif f.what == "unplug":
            bus.unplug() if on else bus.plug()
        elif f.what == "silent":
            (bus.faults.silent.add if on else bus.faults.silent.discard)(f.servo)
        elif f.what == "overload" and on:
            with bus.lock:
                bus.servos[f.servo].fail(HW_OVERLOAD)
