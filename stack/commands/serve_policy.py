"""`stack serve-policy`: load a policy and serve it over zenoh until Ctrl-C (or SIGTERM).

The server itself is stack/transport/server.py; this command chooses and loads the
policy (stack/setup/policies.py), names it, and keeps it up.
"""

from __future__ import annotations

import argparse
import hashlib
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from stack.errors import UserError
from stack.setup import policies
from stack.transport.server import policy_name, serve_policy
from stack.transport.session import load_config


def _identity(choice: Any, seed: int) -> str:
    """A checkpoint is what its files hold; a config name at a seed is its random init."""
    if choice.kind != "checkpoint":
        return f"{choice.kind}:{choice.spec}:seed={seed}"
    path = Path(choice.spec)
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        with f.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return f"checkpoint:{h.hexdigest()}"


def _log_rejection(message: str, count: int) -> None:
    """The first ten problems, then every hundredth: a flood must not become the log."""
    if count <= 10 or count % 100 == 0:
        print(f"serve-policy: request {count} refused: {message}", file=sys.stderr, flush=True)


def serve_policy_main(
    policy_spec: str, listen: str | None = None, *, config: str = "default",
    overrides: list[str] = (), name: str | None = None, seed: int = 0,
) -> int:
    """`stack serve-policy`: load the policy, serve it until Ctrl-C (or SIGTERM)."""
    cfg = load_config(config, overrides)
    listen = listen or cfg.listen[0]
    choice = policies.choose(policy_spec, policies.SCRIPTED, "serve-policy")
    if choice.kind == "scripted":
        raise UserError("--policy scripted cannot be served: the scripted expert reads the "
                        "twin's ground truth; give a checkpoint or a policy config name")
    if choice.kind == "remote":
        raise UserError(f"--policy {policy_spec} is already a served policy: give a checkpoint "
                        f"or a policy config name to serve")
    policy = policies.load(choice, scripted_factory=None, seed=seed)
    server = serve_policy(
        policy, listen, name or policy_name(policy_spec), cfg, identity=_identity(choice, seed),
        on_reject=_log_rejection,
    )
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    print(
        f"serving policy '{server.name}' on {listen} (keys policy/{server.name}/infer, "
        f"/meta); connect with --policy zenoh:{listen}/{server.name}; Ctrl-C stops",
        flush=True,
    )
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        server.close()
    s = server.stats
    print(
        f"stopped: {s['served']} chunks served, {s['rejected']} bad requests rejected, "
        f"{s['failed']} policy failures, {s['busy']} busy",
        file=sys.stderr,
    )
    return 0


def serve_policy_command(args: argparse.Namespace) -> int:
    return serve_policy_main(args.policy, args.listen, config=args.transport,
                             overrides=args.overrides, name=args.name)
