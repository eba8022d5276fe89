"""Run a world under its scripted expert, chunk by chunk, without the stack's executor.

Used by tests, `stack bench twin` and as a reference for what the executor should reproduce.
Each chunk is asked for every `replan` control steps; in between, each control step sets
the chunk's target for the end of that step.
"""

from __future__ import annotations

from collections.abc import Callable

from .tasks import TaskScore


def run_expert(
    world,
    duration: float | None = None,
    control_dt: float = 0.02,
    horizon: int = 17,
    replan: int = 8,
    on_step: Callable[[object], None] | None = None,
    stop_on_success: bool = False,
) -> TaskScore:
    """Roll the expert out for `duration` simulated seconds (None: until its plan ends, plus
    one second to settle). Returns the final score."""
    if not 1 <= replan < horizon:
        raise ValueError(f"replan = {replan}: give 1 <= replan < horizon ({horizon})")
    expert = world.expert()
    expert.reset()
    if duration is None:
        duration = expert.end_time - world.time + 1.0
    steps = round(duration / control_dt)
    chunk, k = None, replan
    for _ in range(steps):
        if k >= replan:
            chunk, k = expert.infer({}, horizon=horizon, dt=control_dt)["actions"], 0
        world.set_targets(chunk[k + 1])
        world.advance(control_dt)
        k += 1
        if on_step is not None:
            on_step(world)
        if stop_on_success and world.score().success:
            break
    return world.score()
