"""`stack serve-policy`: load a policy and serve it until Ctrl-C (or SIGTERM), over zenoh
(the default) or with openpi's websocket protocol (`--protocol openpi`).

The servers themselves are stack/transport/server.py and openpi_server.py; this command
chooses and loads the policy (stack/setup/policies.py), names it, and keeps it up.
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
from stack.transport.messages import policy_meta
from stack.transport.server import policy_name, serve_policy
from stack.transport.session import load_config

OPENPI_LISTEN = "127.0.0.1:8000"  # openpi's port, on loopback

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


def _start_zenoh(policy: Any, listen: str | None, name: str, identity: str, config: str,
                 overrides: list[str]) -> tuple[Any, str]:
    cfg = load_config(config, overrides)
    listen = listen or cfg.listen[0]
    server = serve_policy(policy, listen, name, cfg, identity=identity, on_reject=_log_rejection)
    return server, (f"serving policy '{server.name}' on {listen} (keys policy/{server.name}/"
                    f"infer, /meta); connect with --policy zenoh:{listen}/{server.name}")


def _start_openpi(policy: Any, listen: str | None, name: str, identity: str,
                  prompt: str | None) -> tuple[Any, str]:
    from stack.transport.openpi_client import SERVER
    from stack.transport.openpi_server import OpenpiPolicyServer

    host, port = openpi_address(listen or OPENPI_LISTEN)
    meta = {**policy_meta(policy, name, identity), "server": SERVER}
    try:
        server = OpenpiPolicyServer(policy, host, port, metadata=meta, prompt=prompt,
                                    on_reject=_log_rejection)
    except OSError as e:
        raise UserError(f"cannot listen on {host}:{port} ({e.strerror}): pick another "
                        "--listen HOST:PORT") from None
    url = f"ws://{host}:{server.port}"
    return server, (f"serving policy '{name}' with openpi's protocol on {url}; connect with "
                    f"openpi_client WebsocketClientPolicy('{url}') or --policy openpi:{url}")


def openpi_address(listen: str) -> tuple[str, int]:
    """--listen for openpi: HOST:PORT or ws://HOST:PORT, on loopback only (openpi's
    protocol has no encryption nor authentication: tunnel it, or use zenoh with TLS)."""
    hostport = listen.removeprefix("ws://").rstrip("/")
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) < 65536:
        raise UserError(f"--listen {listen}: give HOST:PORT, e.g. {OPENPI_LISTEN}")
    if host not in ("127.0.0.1", "localhost", "::1", "[::1]"):
        raise UserError(f"--listen {listen}: openpi's protocol has no encryption nor "
                        "authentication, so it listens on loopback only: tunnel it (ssh -L) "
                        "or serve over zenoh with TLS")
    return host.strip("[]"), int(port)


def serve_policy_main(
    policy_spec: str, listen: str | None = None, *, config: str = "default",
    overrides: list[str] = (), name: str | None = None, seed: int = 0,
    protocol: str = "zenoh", prompt: str | None = None,
) -> int:
    """`stack serve-policy`: load the policy, serve it until Ctrl-C (or SIGTERM)."""
    if protocol == "openpi":
        openpi_address(listen or OPENPI_LISTEN)  # bad input before the policy loads
    choice = policies.choose(policy_spec, policies.SCRIPTED, "serve-policy")
    if choice.kind == "scripted":
        raise UserError("--policy scripted cannot be served: the scripted expert reads the "
                        "twin's ground truth; give a checkpoint or a policy config name")
    if choice.kind == "remote":
        raise UserError(f"--policy {policy_spec} is already a served policy: give a checkpoint "
                        f"or a policy config name to serve")
    policy = policies.load(choice, scripted_factory=None, seed=seed)
    name, identity = name or policy_name(policy_spec), _identity(choice, seed)
    if protocol == "openpi":
        server, banner = _start_openpi(policy, listen, name, identity, prompt)
    else:
        server, banner = _start_zenoh(policy, listen, name, identity, config, list(overrides))
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    print(f"{banner}; Ctrl-C stops", flush=True)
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
        f"{s['failed']} policy failures, {s.get('busy', 0)} busy",
        file=sys.stderr,
    )
    return 0


def serve_policy_command(args: argparse.Namespace) -> int:
    return serve_policy_main(args.policy, args.listen, config=args.transport,
                             overrides=args.overrides, name=args.name, protocol=args.protocol,
                             prompt=args.prompt)
