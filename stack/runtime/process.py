"""What the process holds (resident memory, open files, threads): summary.json samples it
at each episode's end, so a long run (a soak, an evaluation) shows whether it grows."""

from __future__ import annotations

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
