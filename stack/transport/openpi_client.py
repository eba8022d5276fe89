"""A policy served with openpi's protocol, with the face of a local one: `--policy
openpi:ws://HOST:PORT` (an openpi server, or `stack serve-policy --protocol openpi`).

The face's facts come from the server's metadata where it is the stack's (policy_meta);
an openpi server says less, so its frames go as openpi's ALOHA runtime sends them (three
cameras at 224 px, no depth) and the chunk's rows are the URL's `?horizon=N` or its
metadata's `horizon`. Every request has a deadline: a reply later than `timeout_s` is
not waited for (PolicyTimeout, the run loop's stalled-policy case) and the connection is
dropped so that a late reply is never taken for the next one; the next request
reconnects.
"""

from __future__ import annotations

import contextlib
import time
from urllib.parse import parse_qs, urlsplit

import numpy as np
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.sync.client import ClientConnection, connect

from robots.aloha.description import CAMERAS
from stack.errors import UserError
from stack.transport.client import PolicyTimeout, PolicyUnreachable, RemotePolicyError
from stack.transport.msgpack_ws import MAX_MESSAGE_BYTES, packb, unpackb
from stack.transport.openpi import to_openpi

PREFIX = "openpi:"
SERVER = "core-vla-stack"  # the metadata's "server" when the stack serves it
OPENPI_IMAGE_SIZE = 224  # openpi's ALOHA runtime letterboxes to 224 x 224


def _horizon(url: str, meta: dict) -> int:
    query = parse_qs(urlsplit(url).query)
    value = (query.get("horizon") or [meta.get("horizon")])[0]
    try:
        h = int(value)
    except (TypeError, ValueError):
        h = 0
    if h < 1:
        raise UserError(f"{PREFIX}{url}: the server's metadata gives no chunk length: add "
                        "?horizon=N (the rows of its action chunk)")
    return h


class OpenpiPolicy:
    """The policy face over openpi's websocket protocol; one caller at a time."""

    supports_guidance = False  # openpi's protocol has no guidance

    def __init__(self, url: str, timeout_s: float = 5.0) -> None:
        self.url, self.timeout_s = url, float(timeout_s)
        self._ws: ClientConnection | None = None
        self._exit = contextlib.ExitStack()  # websockets wants its connection in a `with`
        self.meta = self._connect()
        m, ours = self.meta, self.meta.get("server") == SERVER
        self.ours = ours
        self.name = str(m.get("name", url)) if ours else url
        self.cameras = list(m["cameras"]) if ours else list(CAMERAS)
        self.image_size = m["image_size"] if ours else OPENPI_IMAGE_SIZE
        self.action_dim = int(m.get("action_dim", 14))
        self.state_dim = int(m.get("state_dim", 14))
        self.horizon = _horizon(url, m)
        self.uses_depth = ours
        self.num_action_tokens = m.get("num_action_tokens") if ours else None
        self.capacity_ratio = m.get("capacity_ratio") if ours else None

    def _connect(self) -> dict:
        try:
            self._ws = self._exit.enter_context(
                connect(self.url.split("?")[0], compression=None, max_size=MAX_MESSAGE_BYTES,
                        open_timeout=self.timeout_s))
            meta = unpackb(self._ws.recv(timeout=self.timeout_s))
        except (OSError, TimeoutError, InvalidHandshake, InvalidURI, ConnectionClosed) as e:
            self._drop()
            raise PolicyUnreachable(f"no openpi policy server at {self.url} ({e})") from None
        if not isinstance(meta, dict):
            self._drop()
            raise RemotePolicyError(f"{self.url} sent no metadata map: is it an openpi server?")
        return meta

    def _drop(self) -> None:
        with contextlib.suppress(Exception):
            self._exit.close()
        self._exit = contextlib.ExitStack()
        self._ws = None

    def infer(self, obs: dict, z_mod: int = 1, seed: int = 0, guide: dict | None = None) -> dict:
        t0 = time.perf_counter()
        if self._ws is None:
            self._connect()
        assert self._ws is not None
        try:
            self._ws.send(packb(to_openpi(obs, z_mod, seed, self.ours)))
            reply = self._ws.recv(timeout=self.timeout_s)
        except TimeoutError:
            self._drop()
            raise PolicyTimeout(f"no chunk from {self.url} within {self.timeout_s:.3g} s") from None
        except (ConnectionClosed, OSError) as e:
            self._drop()
            raise PolicyUnreachable(f"openpi policy server {self.url} is gone ({e})") from None
        if isinstance(reply, str):
            raise RemotePolicyError(f"openpi policy server {self.url}: {reply.strip()[-300:]}")
        out = unpackb(reply)
        actions = np.array(out.get("actions") if isinstance(out, dict) else None, np.float32)
        if actions.shape != (self.horizon, self.action_dim):
            raise RemotePolicyError(f"{self.url} sent actions of shape {list(actions.shape)}, "
                                    f"expected [{self.horizon}, {self.action_dim}]")
        timing = dict(out.get("server_timing") or {})
        timing["round_trip_ms"] = (time.perf_counter() - t0) * 1e3
        return {"actions": actions, "routing": list(out.get("routing") or []), "timing": timing}

    def close(self) -> None:
        self._drop()


def connect_openpi(spec: str, timeout_s: float = 5.0) -> OpenpiPolicy:
    url = spec.removeprefix(PREFIX)
    if not url.startswith(("ws://", "wss://")):
        raise UserError(f"--policy {spec}: give openpi:ws://HOST:PORT (or wss://)")
    try:
        return OpenpiPolicy(url, timeout_s)
    except (PolicyUnreachable, RemotePolicyError) as e:
        raise UserError(f"--policy {spec}: {e}: start it (`stack serve-policy --protocol "
                        "openpi`) or check the address") from None
