"""What the process holds (resident memory, open files, threads): summary.json samples it
at each episode's end, so a long run (a soak, an evaluation) shows whether it grows."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import threading
from pathlib import Path

PROC = Path("/proc/self")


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


def release_freed_memory() -> bool:
    """Give the heap's freed pages back to the OS (glibc's malloc_trim; elsewhere nothing).

    Measured here (shared 2-core VM): over 20 `--realtime` fold episodes resident memory
    grew from 959 to 1341 MB (+40%) with open files and threads flat, while Python's live
    allocations stayed flat (tracemalloc): native memory. In-process episodes without
    `--realtime` stay within 3% with this trim (up to 15% without); with it the realtime soak
    still grew 26% (926 to 1164 MB, level from the 10th episode): the realtime path holds
    something more, not yet found. Called at each episode's end, after the robot and
    recording are closed. True where it ran."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):  # not glibc
        return False
    trim(0)
    return True
