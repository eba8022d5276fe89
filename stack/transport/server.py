"""Serving a policy over zenoh (the server; `stack serve-policy` is stack/commands/serve_policy.py).

Two queryables: `policy/{name}/meta` answers at once from zenoh's own thread;
`policy/{name}/infer` only hands the query to a worker thread, which decodes, runs
the policy and replies. So inference never blocks zenoh's event loop (openpi's
server does, DESIGN.md section 14): the meta query, liveliness and other clients
keep being served while a chunk is computed.

A request that is malformed, truncated or of the wrong dtype or shape is answered
with an error reply naming the problem, and counted; the server carries on.
"""

from __future__ import annotations

import atexit
import contextlib
import queue
import re
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

from stack.errors import UserError
from stack.transport import keys
from stack.transport.codec import encode
from stack.transport.messages import (
    decode_request,
    encode_error,
    encode_reply,
    policy_meta,
)
from stack.transport.session import TransportConfig, load_config, open_session

QUEUE_DEPTH = 8  # queries waiting for the worker; beyond that a client is told "busy"


class PolicyServer:
    """A policy served on an open session until `close()`."""

    def __init__(
        self, policy: Any, name: str, session: zenoh.Session, *, owns_session: bool,
        identity: str = "", on_reject: Callable[[str, int], None] | None = None,
    ):
        keys.check_name(name, "policy name")
        self.policy = policy
        self.name = name
        self.meta = policy_meta(policy, name, identity)
        self.stats: Counter[str] = Counter(served=0, rejected=0, failed=0, busy=0)
        self.last_error = ""
        self._on_reject = on_reject  # (message, how many so far) for the operator's log
        self._meta_frame = encode(self.meta)
        self._session = session
        self._owns_session = owns_session
        self._queue: queue.Queue[tuple[zenoh.Query, float] | None] = queue.Queue(QUEUE_DEPTH)
        self._lock = threading.Lock()
        self._worker = threading.Thread(target=self._work, name=f"policy-{name}", daemon=True)
        self._worker.start()
        self._meta_key, self._infer_key = keys.policy_meta(name), keys.policy_infer(name)
        # Direct callbacks: they run on zenoh's thread (both are quick) rather than on a
        # Python thread of zenoh's own, which would also keep the interpreter from exiting.
        self._meta_q = session.declare_queryable(self._meta_key, _direct(self._on_meta))
        self._infer_q = session.declare_queryable(self._infer_key, _direct(self._on_infer))
        self._alive = session.liveliness().declare_token(keys.policy_alive(name))
        atexit.register(self.close)
        self._closed = False

    # zenoh's threads: never block here.
    def _on_meta(self, query: zenoh.Query) -> None:
        with query:
            query.reply(self._meta_key, self._meta_frame)  # its own key, not the query's *

    def _on_infer(self, query: zenoh.Query) -> None:
        try:
            self._queue.put_nowait((query, time.perf_counter()))
        except queue.Full:
            self._count("busy")
            with query:
                query.reply_err(encode_error(f"policy server '{self.name}' is busy: retry"))

    # The worker thread: decode, infer, reply.
    def _work(self) -> None:
        while (item := self._queue.get()) is not None:
            query, arrived = item
            with query:
                try:
                    self._answer(query, arrived)
                except Exception as e:  # a bug of ours must not end the serving, ever
                    self._reject("failed", f"server error: {type(e).__name__}: {e}")
                    with contextlib.suppress(Exception):
                        query.reply_err(encode_error(f"policy server '{self.name}' failed on "
                                                     f"this request: {type(e).__name__}"))

    def _answer(self, query: zenoh.Query, arrived: float) -> None:
        t0 = time.perf_counter()
        payload = query.payload
        try:
            req = decode_request(payload.to_bytes() if payload is not None else b"", self.meta)
        except (ValueError, TypeError, OverflowError) as e:  # a DecodeError, or whatever it holds
            self._reject("rejected", f"bad request: {e}")
            query.reply_err(encode_error(f"bad request: {e}"))
            return
        t1 = time.perf_counter()
        try:
            out = self.policy.infer(
                req["obs"], z_mod=req["z_mod"], seed=req["seed"], guide=req["guide"]
            )
            t2 = time.perf_counter()
            timing = {
                "server_queue_ms": (t0 - arrived) * 1e3,
                "server_decode_ms": (t1 - t0) * 1e3,
                "server_infer_ms": (t2 - t1) * 1e3,
            }
            frame = encode_reply(req["id"], out, timing, self.meta["fingerprint"])
        except Exception as e:  # the policy's failure is the client's problem to handle, not ours
            self._reject("failed", f"policy failed: {type(e).__name__}: {e}")
            query.reply_err(encode_error(f"policy '{self.name}' failed: {type(e).__name__}: {e}"))
            return
        self._count("served")  # before the reply: a client may look as soon as it has it
        query.reply(self._infer_key, frame, express=True)  # a chunk is never batched

    def _count(self, what: str) -> None:
        with self._lock:
            self.stats[what] += 1

    def _reject(self, what: str, message: str) -> None:
        with self._lock:
            self.stats[what] += 1
            self.last_error = message
            count = self.stats["rejected"] + self.stats["failed"]
        if self._on_reject is not None:
            self._on_reject(message, count)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        for entity in (self._alive, self._infer_q, self._meta_q):
            with contextlib.suppress(zenoh.ZError):
                entity.undeclare()
        # Waiting queries are told, not left to time out; then the worker is told to stop
        # (the queue is empty now, so this never blocks, even if the worker is stuck).
        with contextlib.suppress(queue.Empty):
            while (item := self._queue.get_nowait()) is not None:
                with item[0] as query, contextlib.suppress(Exception):
                    query.reply_err(encode_error(f"policy server '{self.name}' is stopping"))
        self._queue.put_nowait(None)
        self._worker.join(timeout=5.0)
        if self._owns_session:
            self._session.close()

    def __enter__(self) -> PolicyServer:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def _direct(fn: Any) -> Any:
    return zenoh.handlers.Callback(fn, indirect=False)


def serve_policy(
    policy: Any, listen: str, name: str, cfg: TransportConfig | None = None, identity: str = "",
    on_reject: Callable[[str, int], None] | None = None,
) -> PolicyServer:
    """Serve `policy` as `policy/{name}/...` on a session listening on `listen`.

    `identity` names what was loaded (see `policy_meta`): clients refuse chunks from a
    server that came back with a different identity."""
    cfg = cfg or load_config()
    try:
        keys.check_name(name, "policy name")
    except ValueError as e:
        raise UserError(str(e)) from None
    session = open_session(cfg, listen=[listen])
    try:
        return PolicyServer(
            policy, name, session, owns_session=True, identity=identity, on_reject=on_reject
        )
    except Exception:
        session.close()
        raise


def policy_name(spec: str) -> str:
    """A key-safe name for what `--policy` named: a config name or a checkpoint's stem."""
    stem = Path(spec).stem if ("/" in spec or "." in spec) else spec
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", stem)[:64] or "policy"
