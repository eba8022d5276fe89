"""Shared fixtures for transport tests: free loopback ports and policy server processes."""

from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


class ServerProcess:
    """The toy policy served by another process, which a test may kill and restart."""

    def __init__(self, endpoint: str, *args: str):
        self.endpoint = endpoint
        self.args = args
        self.proc: subprocess.Popen | None = None

    def start(self, *extra: str, timeout_s: float = 30.0) -> ServerProcess:
        cmd = [sys.executable, str(HERE / "serve_toy.py"), self.endpoint, *self.args, *extra]
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout_s)
        line = self.proc.stdout.readline() if ready else ""
        if line.strip() != "ready":
            self.kill()
            raise RuntimeError(f"toy server did not start: {line!r} {self.proc.stderr.read()}")
        return self

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)


@pytest.fixture
def server_process():
    started: list[ServerProcess] = []

    def make(endpoint: str, *args: str) -> ServerProcess:
        sp = ServerProcess(endpoint, *args)
        started.append(sp)
        return sp

    yield make
    for sp in started:
        sp.kill()


@pytest.fixture
def served_core_tiny(endpoint):
    """core_tiny served by `serve_policy_main` (what `stack serve-policy` runs) elsewhere."""
    code = ("from stack.commands.serve_policy import serve_policy_main; "
            f"serve_policy_main('core_tiny', '{endpoint}')")
    # Bit-identical chunks need the same float summation order on both sides, so the
    # same torch thread count: the server and this process both run one.
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"})
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 60)
        line = proc.stdout.readline() if ready else ""
        assert line.startswith("serving policy 'core_tiny' on " + endpoint), (
            line + (proc.stderr.read() if proc.poll() is not None else ""))
        yield endpoint
    finally:
        torch.set_num_threads(threads)
        proc.terminate()  # SIGTERM: the server closes and reports what it served
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 0 and "chunks served" in err, err
