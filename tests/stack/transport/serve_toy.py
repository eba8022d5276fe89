"""Serve the toy policy (or a policy config) in a process of its own:
`python serve_toy.py ENDPOINT [options]`.

Prints `ready` once serving; killed by the tests that start it.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

from toy_policy import ToyPolicy  # noqa: E402

from stack.transport.server import serve_policy  # noqa: E402
from stack.transport.session import load_config  # noqa: E402


class SlowPolicy(ToyPolicy):
    def __init__(self, weights_seed: int, delay_s: float):
        super().__init__(weights_seed)
        self.delay_s = delay_s

    def infer(self, obs, z_mod=1, seed=0, guide=None):
        time.sleep(self.delay_s)
        return super().infer(obs, z_mod, seed, guide)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("endpoint")
    ap.add_argument("--name", default="toy")
    ap.add_argument("--weights-seed", type=int, default=7)
    ap.add_argument("--delay", type=float, default=0.0)
    ap.add_argument("--config", default="default")
    ap.add_argument("--policy", default="toy", help="toy, or a policy config name (core_tiny)")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    a = ap.parse_args()
    if a.policy != "toy":
        import policy as policy_pkg

        policy = policy_pkg.load(a.policy, seed=0)
        a.name = a.policy
    else:
        policy = SlowPolicy(a.weights_seed, a.delay) if a.delay else ToyPolicy(a.weights_seed)
    server = serve_policy(policy, a.endpoint, a.name, load_config(a.config, a.overrides))
    print("ready", flush=True)
    threading.Event().wait()
    server.close()


if __name__ == "__main__":
    main()
