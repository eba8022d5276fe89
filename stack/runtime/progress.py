"""Progress on stderr for long work (episodes, evaluations)."""

from __future__ import annotations

import sys
from typing import Any

from tqdm import tqdm

from stack.runtime.step import StepRecord, StepSubscriber


def bar(total: int, desc: str, unit: str, enabled: bool = True) -> tqdm:
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        leave=False,
    )


class EpisodeProgress(StepSubscriber):
    """A bar over an episode's control steps, with the score so far."""

    def __init__(self, max_steps: int, desc: str, enabled: bool = True) -> None:
        self.max_steps, self.desc, self.enabled = max_steps, desc, enabled
        self._bar: tqdm | None = None

    def start(self, meta: dict[str, Any]) -> None:
        self._bar = bar(self.max_steps, self.desc, "step", self.enabled)

    def on_step(self, rec: StepRecord) -> None:
        assert self._bar is not None
        self._bar.update(1)
        if rec.step % 25 == 0 and rec.subgoals:
            done = sum(rec.subgoals.values())
            self._bar.set_postfix_str(f"t={rec.t:5.1f}s subgoals {done}/{len(rec.subgoals)}")

    def finish(self, summary: dict[str, Any]) -> None:
        if self._bar is not None:
            self._bar.close()
