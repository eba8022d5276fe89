"""The episode pool's workers end with the process that spawned them, however it died."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_workers_exit_when_the_parent_is_killed():
    if not Path("/proc/self/stat").exists():
        import pytest

        pytest.skip("needs /proc")
    script = textwrap.dedent("""
        import time
        from stack.eval.workers import parallel_map
        for _ in parallel_map(time.sleep, [(120.0,), (120.0,)], 2):
            pass
    """)
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        deadline = time.monotonic() + 60.0
        workers: list[int] = []
        while time.monotonic() < deadline:  # spawned workers (and the resource tracker)
            workers = [c for c in _children(parent.pid)
                       if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()
                       and b"resource_tracker" not in Path(f"/proc/{c}/cmdline").read_bytes()]
            if len(workers) == 2:
                break
            time.sleep(0.2)
        assert len(workers) == 2, workers
        time.sleep(0.5)  # their watch starts first thing, even if the parent is gone by then
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers), "a worker outlived its killed parent"
    finally:
        parent.kill()
