"""What the process holds (resident memory, open files, threads): summary.json samples it
at each episode's end, so a long run (a soak, an evaluation) shows whether it grows."""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import threading
from pathlib import Path

PROC = Path("/proc/self")
# glibc gives a thread that finds the heap busy an arena of its own, up to 8 per core, and
# keeps the pages freed into each: the policy's thread (one per request on the wall clock),
# the recorder's and the cameras' threads left theirs resident. Two are enough for our
# threads; measured in `release_freed_memory`.
HEAP_ARENAS = 2
M_ARENA_MAX = -8  # glibc's malloc.h


def sample() -> dict[str, float | int | None]:
    """{rss_mb, open_files, threads, python_threads}; None where the OS does not say."""
    rss_mb, threads = None, None
    try:
        for line in (PROC / "status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                rss_mb = round(int(line.split()[1]) / 1024.0, 1)  # kB
            elif line.startswith("Threads:"):
                threads = int(line.split()[1])
        open_files = len(os.listdir(PROC / "fd"))
    except OSError:  # not Linux: no /proc
        open_files = None
    return {"rss_mb": rss_mb, "open_files": open_files, "threads": threads,
            "python_threads": threading.active_count()}


def limit_heap_arenas(n: int = HEAP_ARENAS) -> bool:
    """At most `n` glibc heap arenas from now on (call before the process starts threads);
    a MALLOC_ARENA_MAX in the environment wins. True where it took effect (glibc only)."""
    if "MALLOC_ARENA_MAX" in os.environ:
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(M_ARENA_MAX, n))
    except (OSError, AttributeError):  # not glibc
        return False


def release_freed_memory() -> bool:
    """Free the finished episode's objects and give the heap's freed pages back to the OS
    (a full garbage collection, then glibc's malloc_trim; elsewhere only the collection).

    Measured here (shared 2-core VM): over 20 `--realtime` fold episodes resident memory
    grew from 959 to 1341 MB (+40%) with open files and threads flat, while Python's live
    allocations stayed flat (tracemalloc): native memory. In-process episodes without
    `--realtime` stay within 3% with this trim (up to 15% without); with it the realtime soak
    still grew 26% (926 to 1164 MB, level from the 10th episode): the cycles below. Called
    at each episode's end, after the robot and recording are closed. True where the trim
    ran.

    The collection first: an episode's objects hold one another in cycles (the channel and
    its inference's step clock, callbacks, closures over their owners), and with them their
    native memory (the World's MuJoCo model and states, its renderer, mink's
    configuration), which Python's collector frees only at a full pass, episodes later
    (a whole finished episode's World, sensors, executor and channel were still in
    `gc.garbage` after it ended). `stack run --robot aloha_twin --task fold --realtime
    --episodes 20` (2026-12-22, one other single-core job beside it): without the
    collection +23.6% after the first episode (972 to 1201 MB, a sawtooth: the full
    passes); with it +9.1% (962 to 1050), level after the sixth (1032 to 1050, +1.7%;
    from the second +5.1%), open files 13 and threads 20-21 throughout. With it and two
    heap arenas (`limit_heap_arenas`, 9e49913, the same 20 episodes): 763 MB after the
    first, at most 772 after (+1.2%), level throughout, about 200 MB less; open files 13,
    threads 20-21; 18 of 20 folded (the loop beside one other job)."""
    gc.collect()
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):  # not glibc
        return False
    trim(0)
    return True
