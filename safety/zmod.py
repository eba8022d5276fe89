"""z_mod: is depth available and healthy? Decided from the depth monitors alone.

Each depth camera has a gate with hysteresis: it closes at once when its stream is
judged failed, and opens again only after the stream has been fully ok for
`on_after_s` without a break, so a flickering sensor keeps depth off instead of
flapping the policy's routing every few steps. At the first step a gate starts open
if its stream is not failed (there is no history to distrust yet).

`require: all` (the default): z_mod = 1 only while every depth camera's gate is open:
a policy trained on depth from all cameras gets all of it or none, never a partial
set it has not seen. `require: any`: z_mod = 1 while one gate is open, and `usable`
names the cameras whose depth the policy may get.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from safety import events as ev
from safety.config import ZModConfig
from safety.health import HealthState


class Gate:
    """Off at once on failure; on after `on_after_s` of continuous health."""

    def __init__(self, on_after_s: float) -> None:
        self.on_after_s = on_after_s
        self.open: bool | None = None  # None until the first update
        self._ok_since = math.nan

    def update(self, t: float, state: HealthState) -> bool:
        if self.open is None:
            self.open = not state.failed
        if not state.ok:
            self._ok_since = math.nan
            if state.failed:
                self.open = False
        elif not self.open:
            if math.isnan(self._ok_since):
                self._ok_since = t
            if t - self._ok_since >= self.on_after_s - 1e-9:
                self.open = True
        return self.open


class ZMod:
    def __init__(self, cfg: ZModConfig, depth_cams: Sequence[str], enabled: bool = True) -> None:
        self.cfg = cfg
        self.enabled = enabled and bool(depth_cams)
        self._gates = {c: Gate(cfg.on_after_s) for c in depth_cams}
        self.z = 0
        self.usable: list[str] = []
        self._started = False

    def update(self, t: float, depth: Mapping[str, HealthState]) -> list[ev.Event]:
        """Feed this step's depth health per camera; returns the z_mod events."""
        if not self.enabled:
            return []
        missing = HealthState("failed", 0.0, "no depth health reported", "dropout")
        opened = {c: g.update(t, depth.get(c, missing)) for c, g in self._gates.items()}
        self.usable = [c for c, o in opened.items() if o]
        rule = all if self.cfg.require == "all" else any
        z = int(rule(opened.values()))
        first, self._started = not self._started, True
        out: list[ev.Event] = []
        if z == 0 and (self.z == 1 or first):
            bad = [f"{c}/depth: {depth[c].reason}" for c in self._gates
                   if c in depth and depth[c].failed]
            why = "; ".join(bad) or "depth not yet healthy for the hysteresis window"
            out.append(ev.Event(t, ev.Z_MOD_OFF, why if not first else f"at start: {why}"))
        elif z == 1 and self.z == 0 and not first:
            out.append(ev.Event(t, ev.Z_MOD_ON, f"depth healthy for {self.cfg.on_after_s:g} s"))
        self.z = z
        return out
