"""A policy served with openpi's protocol, for `openpi_client.WebsocketClientPolicy`
(`stack serve-policy --protocol openpi`).

On connect the server sends its metadata; then each binary message is an observation
(openpi.py says which keys) and each answer `{"actions": float32 [H+1, 14],
"server_timing": {"infer_ms"}}`. A request that cannot be served is answered with a
text frame naming the problem, which openpi's client raises as an error; unlike
openpi's own server the connection stays open and the server carries on. Each
connection has its own thread, so one client's inference never stalls another's
connection (openpi's server blocks its event loop: DESIGN.md section 14); the policy
itself runs one request at a time. `GET /healthz` answers "OK", as openpi's does.
"""

from __future__ import annotations

import http
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import msgpack
from websockets.exceptions import ConnectionClosed
from websockets.sync.server import ServerConnection, serve

from stack.transport.msgpack_ws import MAX_MESSAGE_BYTES, packb, unpackb
from stack.transport.openpi import BadObservation, from_openpi


class OpenpiPolicyServer:
    """Serves `policy` on ws://host:port in a thread until `close()`."""

    def __init__(self, policy: Any, host: str = "127.0.0.1", port: int = 0, *,
                 metadata: dict | None = None, prompt: str | None = None,
                 on_reject: Callable[[str, int], None] | None = None) -> None:
        self.policy, self.metadata, self.prompt = policy, metadata or {}, prompt
        self.stats: Counter[str] = Counter(served=0, rejected=0, failed=0)
        self._on_reject = on_reject
        self._infer_lock, self._stats_lock = threading.Lock(), threading.Lock()
        self._server = serve(self._handle, host, port, compression=None,
                             max_size=MAX_MESSAGE_BYTES, process_request=_health)
        self.host, self.port = self._server.socket.getsockname()[:2]
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True,
                                        name="openpi-server")
        self._thread.start()

    def _handle(self, ws: ServerConnection) -> None:
        try:
            ws.send(packb(self.metadata))
            for message in ws:
                ws.send(self._answer(message))
        except ConnectionClosed:
            pass

    def _answer(self, message: bytes | str) -> bytes | str:
        try:
            if not isinstance(message, bytes):
                raise BadObservation("a text frame: send msgpack bytes")
            p = self.policy
            obs, z_mod, seed = from_openpi(unpackb(message), p.cameras, p.image_size,
                                           self.prompt)
        except (BadObservation, ValueError, TypeError, msgpack.UnpackException) as e:
            return self._reject("rejected", f"bad observation: {e}")
        t0 = time.perf_counter()
        try:
            with self._infer_lock:
                out = self.policy.infer(obs, z_mod=z_mod, seed=seed)
        except Exception as e:  # the policy's failure is the client's to handle, not ours
            return self._reject("failed", f"policy failed: {type(e).__name__}: {e}")
        with self._stats_lock:
            self.stats["served"] += 1
        # routing is ours (the review's routing view); openpi's clients ignore it
        return packb({"actions": out["actions"], "routing": out.get("routing", []),
                      "server_timing": {"infer_ms": (time.perf_counter() - t0) * 1e3}})

    def _reject(self, what: str, message: str) -> str:
        with self._stats_lock:
            self.stats[what] += 1
            count = self.stats["rejected"] + self.stats["failed"]
        if self._on_reject is not None:
            self._on_reject(message, count)
        return message

    def close(self) -> None:
        self._server.shutdown()
        self._thread.join(timeout=5.0)

    def __enter__(self) -> OpenpiPolicyServer:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def _health(connection: ServerConnection, request: Any) -> Any:
    if request.path == "/healthz":
        return connection.respond(http.HTTPStatus.OK, "OK\n")
    return None
