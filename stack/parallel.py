"""Seeded episodes over worker processes (evaluation, demonstrations).

Each worker builds its run context once (configs, policy) and then runs whole
episodes; an episode depends only on its seed, so the result is the same whichever
worker ran it and in whatever order.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from stack import assemble

EpisodeFn = Callable[[assemble.RunContext, int], dict[str, Any]]

_ctx: assemble.RunContext | None = None
_fn: EpisodeFn | None = None


def _init(prepare_kwargs: dict[str, Any], fn: EpisodeFn) -> None:
    global _ctx, _fn
    import torch

    torch.set_num_threads(1)  # one core per worker process
    _ctx, _fn = assemble.prepare(**prepare_kwargs), fn


def _one(seed: int) -> dict[str, Any]:
    assert _ctx is not None and _fn is not None
    return _fn(_ctx, seed)


def run_seeds(
    ctx: assemble.RunContext,
    prepare_kwargs: dict[str, Any],
    seeds: list[int],
    fn: EpisodeFn,
    workers: int,
) -> Iterator[tuple[int, dict[str, Any]]]:
    """Yield (seed, result) as episodes finish; `fn` must be a module-level function."""
    if workers <= 1 or len(seeds) <= 1:
        for s in seeds:
            yield s, fn(ctx, s)
        return
    # spawn: MuJoCo's GL contexts and torch's threads do not survive a fork.
    with ProcessPoolExecutor(
        min(workers, len(seeds)),
        mp_context=mp.get_context("spawn"),
        initializer=_init,
        initargs=(prepare_kwargs, fn),
    ) as pool:
        futures = {pool.submit(_one, s): s for s in seeds}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
