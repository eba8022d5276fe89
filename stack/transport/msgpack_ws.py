"""openpi's policy protocol (a websocket, msgpack frames), for side-by-side benchmarks.

openpi serves a policy on a websocket: on connect the server sends its metadata, then
each client message is an observation and each answer an action dict, msgpack-packed
with numpy arrays as `{"__ndarray__": True, "data", "dtype", "shape"}`. We speak it
with msgpack and websockets directly: openpi-client pins numpy < 2, which rerun
cannot live with (DESIGN.md section 14). The stack itself uses zenoh; this exists so
`stack bench transport` can measure the same payload both ways.
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

import msgpack
import numpy as np
from websockets.sync.client import connect
from websockets.sync.server import serve

from stack.transport.codec import DTYPES


def _pack_array(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "OVU":
            raise ValueError(f"unsupported dtype {obj.dtype}")
        return {b"__ndarray__": True, b"data": obj.tobytes(), b"dtype": obj.dtype.str,
                b"shape": obj.shape}
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


MAX_MESSAGE_BYTES = 64 * 1024 * 1024  # 3 RGB + 3 depth at 224^2 are ~1 MB


def _unpack_array(obj: dict) -> Any:
    if b"__ndarray__" not in obj:
        return obj
    data, dtype, shape = obj.get(b"data"), obj.get(b"dtype"), obj.get(b"shape")
    # the zenoh codec's fixed numeric dtypes: an object dtype would make pointers of bytes
    dt = DTYPES.get(dtype) if isinstance(dtype, str) else None
    if dt is None or not isinstance(data, bytes):
        raise ValueError(f"array of dtype {dtype!r}: only numeric arrays are accepted")
    if not (isinstance(shape, list | tuple) and all(type(d) is int and d >= 0 for d in shape)
            and int(np.prod(shape, dtype=np.int64)) * dt.itemsize == len(data)):
        raise ValueError(f"array shape {shape!r} does not match its {len(data)} bytes")
    return np.frombuffer(data, dtype=dt).reshape(shape)


def packb(obj: Any) -> bytes:
    return msgpack.packb(obj, default=_pack_array)


def unpackb(data: bytes) -> Any:
    return msgpack.unpackb(data, object_hook=_unpack_array)


class WebsocketPolicyServer:
    """Serves `policy.infer(obs)` on ws://host:port in a thread, openpi style."""

    def __init__(self, policy: Any, host: str = "127.0.0.1", port: int = 0,
                 metadata: dict | None = None):
        self.policy = policy
        self.metadata = metadata or {}
        self._server = serve(self._handle, host, port, compression=None, max_size=MAX_MESSAGE_BYTES)
        self.port = self._server.socket.getsockname()[1]
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()

    def _handle(self, ws: Any) -> None:
        ws.send(packb(self.metadata))
        for message in ws:
            obs = unpackb(message)
            ws.send(packb(self.policy.infer(obs)))

    def close(self) -> None:
        self._server.shutdown()
        self._thread.join(timeout=5.0)


class WebsocketPolicyClient:
    def __init__(self, host: str, port: int, timeout_s: float = 5.0):
        self._exit = contextlib.ExitStack()
        self._ws = self._exit.enter_context(
            connect(f"ws://{host}:{port}", compression=None, max_size=MAX_MESSAGE_BYTES,
                    open_timeout=timeout_s)
        )
        self._timeout_s = timeout_s
        self.metadata = unpackb(self._ws.recv(timeout=timeout_s))

    def infer(self, obs: dict) -> dict:
        self._ws.send(packb(obs))
        return unpackb(self._ws.recv(timeout=self._timeout_s))

    def close(self) -> None:
        self._exit.close()
