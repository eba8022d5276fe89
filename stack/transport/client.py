"""A policy served over zenoh, with the face of a local one (DESIGN.md section 8).

`connect_policy("zenoh:tcp/HOST:PORT[/NAME]", timeout_s)` asks the server what it
serves (the meta query) and returns a `RemotePolicy`. Every `infer()` has a deadline:
a reply later than `timeout_s` is never waited for, it raises `PolicyTimeout`, which
the run loop treats like any stalled policy (the watchdog case: keep the old chunk,
then a safe hold). Zenoh keeps reconnecting to the endpoint in the background, so
once the server is back the next request simply succeeds; if it came back serving a
different policy, requests fail with `RemotePolicyError` rather than mixing chunks.
"""

from __future__ import annotations

import atexit
import itertools
import re
import time
from collections import Counter
from typing import Any

import numpy as np
import zenoh

from stack.errors import PolicyUnavailable, UserError
from stack.transport import keys
from stack.transport.codec import DecodeError, decode
from stack.transport.messages import (
    check_meta,
    decode_error,
    decode_reply,
    encode_request,
)
from stack.transport.session import TransportConfig, check_endpoint, load_config, open_session

PREFIX = "zenoh:"
_SPEC = re.compile(r"^(?P<endpoint>[a-z]+/[^/]+?)(?:/(?P<name>[A-Za-z0-9_.\-]+))?$")


class PolicyTimeout(PolicyUnavailable):
    """No chunk before the deadline: the run loop's watchdog case."""


class PolicyUnreachable(PolicyTimeout):
    """No server answers at all (it died, or the link is down and reconnecting)."""


class RemotePolicyError(PolicyUnavailable):
    """The server answered, but not with a chunk: it rejected the request or failed."""


class RemotePolicy:
    """The policy face over zenoh. Not thread-safe: one caller at a time, as a policy."""

    def __init__(
        self, session: zenoh.Session, meta: dict[str, Any], endpoint: str, timeout_s: float
    ):
        self.meta = meta
        self.endpoint = endpoint
        self.timeout_s = float(timeout_s)
        self.stats: Counter[str] = Counter(ok=0, timeout=0, unreachable=0, error=0, bad_reply=0)
        self._session = session
        self._key = keys.policy_infer(meta["name"])
        self._ids = itertools.count(1)
        atexit.register(self.close)  # an open session can hang interpreter exit

    name = property(lambda self: self.meta["name"])
    cameras = property(lambda self: list(self.meta["cameras"]))
    image_size = property(lambda self: self.meta["image_size"])
    action_dim = property(lambda self: self.meta["action_dim"])
    horizon = property(lambda self: self.meta["horizon"])
    supports_guidance = property(lambda self: self.meta["supports_guidance"])
    state_dim = property(lambda self: self.meta["state_dim"])
    uses_depth = property(lambda self: self.meta.get("uses_depth", True))
    num_action_tokens = property(lambda self: self.meta.get("num_action_tokens"))
    capacity_ratio = property(lambda self: self.meta.get("capacity_ratio"))

    def infer(self, obs: dict, z_mod: int = 1, seed: int = 0, guide: dict | None = None) -> dict:
        request_id = next(self._ids)
        t0 = time.perf_counter()
        try:
            payload = encode_request(request_id, obs, int(z_mod), int(seed), guide)
        except (ValueError, KeyError, TypeError) as e:
            raise ValueError(f"cannot send this observation to the policy server: {e}") from None
        # One server answers one key: no consolidation (zenoh's default holds a reply back
        # until the query's end), and express (sent at once, never batched).
        replies = self._session.get(
            self._key, payload=payload, timeout=self.timeout_s,
            consolidation=zenoh.ConsolidationMode.NONE, express=True,
        )
        try:
            reply = replies.recv()
        except zenoh.ZError:
            waited = time.perf_counter() - t0
            if waited < 0.5 * self.timeout_s:  # closed at once: no queryable matched
                self.stats["unreachable"] += 1
                raise PolicyUnreachable(
                    f"policy server '{self.name}' at {self.endpoint} is not reachable "
                    f"(reconnecting in the background)"
                ) from None
            self.stats["timeout"] += 1
            raise PolicyTimeout(
                f"no chunk from policy server '{self.name}' at {self.endpoint} "
                f"within {self.timeout_s:.3g} s"
            ) from None
        if reply.err is not None:
            message = decode_error(reply.err.payload.to_bytes())
            if message is None and time.perf_counter() - t0 < 0.9 * self.timeout_s:
                self.stats["bad_reply"] += 1  # neither ours nor zenoh's deadline
                raise RemotePolicyError(
                    f"policy server '{self.name}' answered with an error that is not the "
                    "stack's protocol: is it a stack policy server?")
            if message is None:  # not the server's: zenoh's own "Timeout" at the deadline
                self.stats["timeout"] += 1
                raise PolicyTimeout(
                    f"no chunk from policy server '{self.name}' at {self.endpoint} "
                    f"within {self.timeout_s:.3g} s"
                )
            self.stats["error"] += 1
            raise RemotePolicyError(f"policy server '{self.name}': {message}")
        try:
            out = decode_reply(reply.ok.payload.to_bytes(), self.meta, request_id)
        except DecodeError as e:
            self.stats["bad_reply"] += 1
            raise RemotePolicyError(f"policy server '{self.name}' sent a bad reply: {e}") from None
        if out["fingerprint"] != self.meta["fingerprint"]:
            self.stats["error"] += 1
            raise RemotePolicyError(
                f"the server at {self.endpoint} now serves a different '{self.name}' "
                f"(restarted with another checkpoint?): reconnect to use it"
            )
        self.stats["ok"] += 1
        timing = dict(out["timing"])
        timing["round_trip_ms"] = (time.perf_counter() - t0) * 1e3
        # The reply's arrays are views into a read-only frame; the executor owns its chunk.
        return {"actions": np.array(out["actions"]), "routing": out["routing"], "timing": timing}

    def close(self) -> None:
        atexit.unregister(self.close)
        if not self._session.is_closed():
            self._session.close()

    def __enter__(self) -> RemotePolicy:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def parse_spec(spec: str) -> tuple[str, str | None]:
    """`zenoh:tcp/127.0.0.1:17447[/name]` -> (endpoint, name or None)."""
    text = spec[len(PREFIX):] if spec.startswith(PREFIX) else spec
    m = _SPEC.match(text)
    if not m:
        raise UserError(
            f"--policy {spec}: write zenoh:PROTO/HOST:PORT[/NAME], "
            f"e.g. zenoh:tcp/127.0.0.1:17447/core_tiny"
        )
    check_endpoint(m.group("endpoint"))
    return m.group("endpoint"), m.group("name")


def connect_policy(
    spec: str, timeout_s: float | None = None, cfg: TransportConfig | None = None
) -> RemotePolicy:
    """A `RemotePolicy` for `spec`; no server, several without a name, or a bad endpoint:
    one clear `UserError`."""
    cfg = cfg or load_config()
    timeout_s = cfg.request_timeout_s if timeout_s is None else timeout_s
    if not 0 < timeout_s <= 600:
        raise UserError(f"remote policy timeout must be in (0, 600] s, got {timeout_s}")
    endpoint, name = parse_spec(spec)
    session = open_session(cfg, listen=[], connect=[endpoint])
    try:
        meta = _ask_meta(session, endpoint, name, max(timeout_s, 0.5))
    except BaseException:
        session.close()
        raise
    return RemotePolicy(session, meta, endpoint, timeout_s)


def _ask_meta(
    session: zenoh.Session, endpoint: str, name: str | None, timeout_s: float
) -> dict[str, Any]:
    selector = keys.policy_meta(name) if name else keys.ALL_POLICY_METAS
    deadline = time.monotonic() + timeout_s
    metas: dict[str, dict] = {}
    refused: list[str] = []  # what answered but could not be used
    # The link may still be coming up right after open: ask again until the deadline.
    while not metas and time.monotonic() < deadline:
        left = max(0.05, deadline - time.monotonic())
        replies = session.get(selector, target=zenoh.QueryTarget.ALL, timeout=min(left, 1.0))
        for reply in replies:
            if reply.ok is None:
                continue
            try:
                meta = check_meta(decode(reply.ok.payload.to_bytes()))
            except DecodeError as e:
                refused.append(str(e))
                continue
            if name is not None and meta["name"] != name:
                refused.append(f"meta: asked for '{name}', it calls itself '{meta['name']}'")
                continue
            metas[meta["name"]] = meta
        if not metas:
            time.sleep(0.05)
    if not metas and refused:
        raise UserError(
            f"a policy server at {endpoint} answered with a description this client cannot "
            f"use ({refused[-1]}): run the same stack version on both sides"
        )
    if not metas:
        who = f"policy '{name}'" if name else "policy server"
        refused = "" if session.info.peers_zid() else " (nothing accepted the connection)"
        raise UserError(
            f"no {who} answers at {endpoint}{refused}: start one with "
            f"`stack serve-policy --policy P --listen {endpoint}` or check the endpoint "
            f"and credentials"
        )
    if len(metas) > 1:
        raise UserError(
            f"{endpoint} serves several policies ({', '.join(sorted(metas))}): "
            f"name one, e.g. {PREFIX}{endpoint}/{sorted(metas)[0]}"
        )
    return next(iter(metas.values()))
