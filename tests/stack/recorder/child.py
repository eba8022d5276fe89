"""A recording process for the robustness tests: `python child.py OUT.rrd MODE`.

MODE kill: records at 50 Hz, prints `flushed N` once N >= 20 steps are on disk, then
keeps recording until it is killed. MODE fsize=BYTES: the file may not grow past BYTES
(RLIMIT_FSIZE, a real write failure), the episode runs to its end and prints the
recorder's status as JSON.
"""

from __future__ import annotations

import json
import resource
import signal
import sys
import time

from stack.recorder import Recorder, WriterSettings
from tests.stack.recorder import episode


def main(path: str, mode: str) -> int:
    settings = WriterSettings(flush_interval_s=0.1, flush_timeout_s=2.0)
    problems = []
    if mode.startswith("fsize="):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a dead process
        limit = int(mode.split("=")[1])
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    rec = Recorder(path, settings, on_problem=lambda kind, detail: problems.append(kind))
    rec.start(episode.meta())
    announced = False
    steps = 0
    for r in episode.records(100_000 if mode == "kill" else 150):
        rec.on_step(r)
        steps += 1
        time.sleep(0.02)
        if mode == "kill" and not announced and rec.status["flushed"] >= 20:
            print(f"flushed {rec.status['flushed']}", flush=True)
            announced = True
    rec.finish({"steps": steps})
    print(json.dumps({"steps": steps, "problems": problems, **rec.status}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
