"""Seeded episodes over worker processes (evaluation, demonstrations, drills).

One pool for all of them: `parallel_map` runs a module-level function over items in
spawned processes (one torch thread each) and yields results as they finish. An
episode depends only on its seed, so a result is the same whichever worker ran it and
in whatever order. `run_seeds` is the common case: each worker prepares its run
context once (configs, policy) and then runs whole episodes. `run_jobs` runs episodes of
many settings (a results table's cells) over one pool, each worker preparing a setting
when its first episode comes and keeping the few it used last.
"""

from __future__ import annotations

import functools
import json
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from stack.runtime import process
from stack.setup import assemble

EpisodeFn = Callable[[assemble.RunContext, int], dict[str, Any]]

_ctx: assemble.RunContext | None = None
_fn: EpisodeFn | None = None


def _exit_with_parent(parent: int, period_s: float = 1.0) -> None:
    """End this worker once the process that spawned it is gone. A pool's workers block
    on its task queue, whose pipe every worker holds open too, so a parent killed (kill,
    OOM, a closed terminal) never gives them an end of file: they would wait, or run
    episodes for no one, for ever, each holding its policy and twin (seen here: a worker
    of a killed `stack eval` still there 43 minutes later, 775 MB resident). `parent`: the
    spawner's pid, as it knew it (it may be gone before this worker starts)."""

    def watch() -> None:
        while os.getppid() == parent:  # a dead parent's children are re-parented
            time.sleep(period_s)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _one_thread(parent: int, init: Callable[..., None] | None, *initargs: Any) -> None:
    process.limit_heap_arenas()  # as the parent (stack/cli.py), before this one's threads
    _exit_with_parent(parent)
    import torch

    # Ctrl-C reaches the whole process group; only the parent acts on it (it keeps the
    # finished rows and stops the workers), so a worker never dies half-way through a
    # result it is sending back.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    torch.set_num_threads(1)  # one core per worker process
    if init is not None:
        init(*initargs)


def parallel_map(fn: Callable[..., Any], items: Sequence[Any], workers: int,
                 initializer: Callable[..., None] | None = None,
                 initargs: tuple[Any, ...] = ()) -> Iterator[tuple[int, Any]]:
    """Yield (index, fn(*item)) as each finishes; `fn` must be a module-level function
    and each item a tuple of its arguments."""
    # spawn: MuJoCo's GL contexts and torch's threads do not survive a fork.
    others = set(mp.active_children())
    pool = ProcessPoolExecutor(
        min(workers, len(items)),
        mp_context=mp.get_context("spawn"),
        initializer=_one_thread,
        initargs=(os.getpid(), initializer, *initargs),
    )
    try:
        futures = {pool.submit(fn, *item): i for i, item in enumerate(items)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    except BaseException:  # interrupted, or the caller stopped early: no episode is waited for
        pool.shutdown(wait=False, cancel_futures=True)
        for worker in set(mp.active_children()) - others:
            worker.terminate()
        raise
    pool.shutdown(wait=True)


def _init(prepare_kwargs: dict[str, Any], fn: EpisodeFn) -> None:
    global _ctx, _fn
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
    items = [(s,) for s in seeds]
    for i, result in parallel_map(_one, items, workers, _init, (prepare_kwargs, fn)):
        yield seeds[i], result


# A worker keeps the settings it used last: jobs come cell by cell, so a small cache hits
# and a long table does not hold every policy at once.
@functools.lru_cache(maxsize=4)
def _prepared(kwargs_json: str) -> assemble.RunContext:
    return assemble.prepare(**json.loads(kwargs_json))


def _job(fn: EpisodeFn, kwargs_json: str, seed: int) -> dict[str, Any]:
    return fn(_prepared(kwargs_json), seed)


def run_jobs(jobs: Sequence[tuple[dict[str, Any], int]], fn: EpisodeFn,
             workers: int) -> Iterator[tuple[int, dict[str, Any]]]:
    """Yield (index, result) as the episodes `jobs` name, (prepare() keywords, seed) each,
    finish; one pool for all of them (a pool per setting would pay the workers' start,
    seconds each, per cell). `fn` must be a module-level function (or a partial of one)."""
    items = [(fn, json.dumps(kw, sort_keys=True), seed) for kw, seed in jobs]
    if workers <= 1 or len(items) <= 1:
        for i, item in enumerate(items):
            yield i, _job(*item)
        return
    yield from parallel_map(_job, items, workers)
