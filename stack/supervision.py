"""The loop's view of safety: health -> z_mod, holds, chunk checks (wires safety/ in).

safety/ decides (plain logic); this module feeds it what the loop knows each step and
carries out its decisions on the executor (safe hold through ruckig, resume).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stack.step import ChunkEvent, SafetyEvent


@dataclass
class Verdict:
    z_mod: int
    health: dict[str, dict[str, Any]] = field(default_factory=dict)
    events: list[SafetyEvent] = field(default_factory=list)
    hold: bool = False
    abort: str = ""


class Supervision:
    """Interim: z_mod from whether every camera delivered a finite depth frame."""

    def __init__(self, cameras: tuple[str, ...]) -> None:
        self.cameras = cameras
        self._z: int | None = None

    def observe(self, obs: Any, *, step: int, inference: Any, executor: Any) -> Verdict:
        ok = all(
            c in obs.cams
            and obs.cams[c].depth is not None
            and bool(np.isfinite(obs.cams[c].depth).any())
            for c in self.cameras
        )
        z = int(ok)
        events = []
        if self._z is not None and z != self._z:
            events.append(SafetyEvent(obs.stamp, "z_mod_on" if z else "z_mod_off", ""))
        self._z = z
        return Verdict(z_mod=z, events=events)

    def check_chunk(self, chunk: ChunkEvent, t: float) -> list[SafetyEvent]:
        if self.chunk_ok(chunk):
            return []
        return [SafetyEvent(t, "policy_nan", f"chunk from step {chunk.obs_step} rejected")]

    def chunk_ok(self, chunk: ChunkEvent) -> bool:
        return bool(np.all(np.isfinite(chunk.actions)))
