"""The policy protocol's three messages, and the checks each side applies to them.

- meta: what the served policy is (cameras, image size, action dim, horizon, ...);
- request: an observation (DESIGN.md section 4), z_mod, seed and the optional
  real-time-chunking guide;
- reply: the chunk, the routing and the server's timing.

`codec` makes sure a frame is well formed; this module makes sure it is the right
message, with the right dtypes and shapes, before a policy or an executor sees it.
Every problem is a `DecodeError` naming the field.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from stack.transport import keys
from stack.transport.codec import DecodeError, decode, encode

if TYPE_CHECKING:
    from policy.face import PolicyFace

VERSION = 1
MAX_IMAGE_SIDE = 4096
MAX_PROMPT_CHARS = 4096
MAX_NAME_CHARS = 64
SEED_RANGE = (0, 2**63)


# -- meta -------------------------------------------------------------------------------


def policy_meta(policy: PolicyFace, name: str, identity: str = "") -> dict[str, Any]:
    """The served policy's description, read from the policy face.

    Its fingerprint covers the description, `identity` (what the server loaded, e.g. a
    checkpoint's hash) and the policy's own `fingerprint` attribute if it has one, so
    a restarted server with the same weights is the same policy and any other is not.
    """
    meta = {
        "v": VERSION,
        "name": name,
        "cameras": [str(c) for c in policy.cameras],
        "image_size": _plain(policy.image_size),
        "action_dim": int(policy.action_dim),
        "state_dim": int(policy.state_dim),
        "horizon": int(policy.horizon),  # rows of a chunk (H + 1), as the policy face says
        "supports_guidance": bool(policy.supports_guidance),
        "num_action_tokens": _plain(policy.num_action_tokens),
        "capacity_ratio": _plain(policy.capacity_ratio),
    }
    # Lets a client notice that the server came back with a different policy.
    own = str(getattr(policy, "fingerprint", ""))
    meta["fingerprint"] = hashlib.sha256(
        json.dumps([meta, identity, own], sort_keys=True).encode()
    ).hexdigest()[:16]
    return meta


def check_meta(tree: Any) -> dict[str, Any]:
    m = _mapping(tree, "meta")
    _require(m.get("v") == VERSION, f"meta: protocol version {m.get('v')!r}, expected {VERSION}")
    cams = m.get("cameras")
    _require(isinstance(cams, list) and all(_is_name(c) for c in cams), "meta: bad 'cameras'")
    for key in ("action_dim", "state_dim", "horizon"):
        _require(type(m.get(key)) is int and 0 < m[key] <= 4096, f"meta: bad '{key}'")
    _require(keys.is_name(m.get("name")), "meta: bad 'name'")
    size = m.get("image_size")  # what the client letterboxes every frame to
    _require(size is None or (type(size) is int and 0 < size <= MAX_IMAGE_SIDE),
             f"meta: 'image_size' must be a whole number of pixels in 1..{MAX_IMAGE_SIDE}")
    _require(isinstance(m.get("fingerprint"), str), "meta: bad 'fingerprint'")
    _require(isinstance(m.get("supports_guidance"), bool), "meta: bad 'supports_guidance'")
    return m


# -- request ----------------------------------------------------------------------------


def encode_request(
    request_id: int, obs: dict, z_mod: int, seed: int, guide: dict | None
) -> bytes:
    body = {
        "images": dict(obs.get("images") or {}),
        "depth": dict(obs.get("depth") or {}),
        "state": obs["state"],
        "prompt": obs.get("prompt", ""),
    }
    return encode(
        {"v": VERSION, "id": request_id, "obs": body, "z_mod": z_mod, "seed": seed,
         "guide": guide}
    )


def decode_request(data: bytes, meta: dict[str, Any]) -> dict[str, Any]:
    """A checked request: {"id", "obs", "z_mod", "seed", "guide"}."""
    r = _mapping(decode(data), "request")
    _require(set(r) == {"v", "id", "obs", "z_mod", "seed", "guide"},
             "request: wrong set of fields")
    _require(r["v"] == VERSION, f"request: protocol version {r['v']!r}, expected {VERSION}")
    _require(type(r["id"]) is int, "request: 'id' must be an integer")
    _require(r["z_mod"] in (0, 1) and type(r["z_mod"]) is int, "request: 'z_mod' must be 0 or 1")
    _require(type(r["seed"]) is int and SEED_RANGE[0] <= r["seed"] < SEED_RANGE[1],
             "request: 'seed' must be an integer in [0, 2^63)")
    r["obs"] = _check_obs(r["obs"], meta)
    r["obs"]["state"] = r["obs"]["state"].copy()
    if r["guide"] is not None:
        r["guide"] = _check_guide(r["guide"], meta)
        for k in ("actions", "weights"):
            r["guide"][k] = r["guide"][k].copy()
    # Small arrays are the policy's own (writable) copies; camera frames stay read-only
    # views into the received frame (no 1 MB copy per chunk): a policy must not write
    # into its observation's images.
    return r


def _check_obs(obs: Any, meta: dict[str, Any]) -> dict[str, Any]:
    o = _mapping(obs, "obs")
    _require(set(o) == {"images", "depth", "state", "prompt"}, "obs: wrong set of fields")
    cams = set(meta["cameras"])
    for kind, dtype, ndim in (("images", np.uint8, 3), ("depth", np.float32, 2)):
        frames = _mapping(o[kind], f"obs.{kind}")
        for cam, frame in frames.items():
            if cam not in cams:
                raise DecodeError(f"obs.{kind}: unknown camera '{cam}'")
            _array(frame, f"obs.{kind}.{cam}", dtype, ndim)
            h, w = frame.shape[:2]
            if not (0 < h <= MAX_IMAGE_SIDE and 0 < w <= MAX_IMAGE_SIDE):
                raise DecodeError(f"obs.{kind}.{cam}: size {h} x {w} outside 1..{MAX_IMAGE_SIDE}")
            if ndim == 3 and frame.shape[2] != 3:
                raise DecodeError(f"obs.{kind}.{cam}: expected H x W x 3, got {frame.shape}")
    state = _array(o["state"], "obs.state", np.float32, ndim=1)
    if state.shape != (meta["state_dim"],):
        raise DecodeError(f"obs.state: expected {meta['state_dim']} values, got {state.shape}")
    if not (isinstance(o["prompt"], str) and len(o["prompt"]) <= MAX_PROMPT_CHARS):
        raise DecodeError(f"obs.prompt: must be a string of at most {MAX_PROMPT_CHARS} characters")
    return o


def _check_guide(guide: Any, meta: dict[str, Any]) -> dict[str, Any]:
    """The real-time-chunking guide: actions and weights, and optionally max_weight and
    the executor's `frozen` count; passed on to the policy exactly as the executor made it."""
    g = _mapping(guide, "guide")
    _require({"actions", "weights"} <= set(g) <= {"actions", "weights", "max_weight", "frozen"},
             "guide: needs actions and weights (and may have max_weight, frozen), nothing else")
    rows = meta["horizon"]
    a = _array(g["actions"], "guide.actions", np.float32, ndim=2)
    if a.shape != (rows, meta["action_dim"]):
        raise DecodeError(f"guide.actions: expected {(rows, meta['action_dim'])}, got {a.shape}")
    w = _array(g["weights"], "guide.weights", np.float32, ndim=1)
    if w.shape != (rows,):
        raise DecodeError(f"guide.weights: expected ({rows},), got {w.shape}")
    if "max_weight" in g:
        mw = g["max_weight"]
        _require(type(mw) in (int, float) and math.isfinite(mw), "guide.max_weight: not a number")
    if "frozen" in g:
        _require(type(g["frozen"]) is int and 0 <= g["frozen"] <= rows,
                 "guide.frozen: must be an integer in [0, horizon]")
    return g


# -- reply ------------------------------------------------------------------------------


def encode_reply(request_id: int, out: dict, timing: dict[str, float], fingerprint: str) -> bytes:
    own = out.get("timing") or {}
    timing = {**{f"policy_{k}": float(v) for k, v in own.items()
                 if isinstance(v, (int, float, np.number)) and math.isfinite(v)}, **timing}
    return encode(
        {"v": VERSION, "id": request_id, "fingerprint": fingerprint,
         "actions": np.asarray(out["actions"]), "routing": list(out.get("routing") or []),
         "timing": timing}
    )


def decode_reply(data: bytes, meta: dict[str, Any], request_id: int) -> dict[str, Any]:
    r = _mapping(decode(data), "reply")
    _require(set(r) == {"v", "id", "fingerprint", "actions", "routing", "timing"},
             "reply: wrong set of fields")
    _require(r["v"] == VERSION, f"reply: protocol version {r['v']!r}, expected {VERSION}")
    _require(type(r["id"]) is int and r["id"] == request_id,
             f"reply: answers request {r['id']!r}, not {request_id}")
    a = _array(r["actions"], "reply.actions", np.float32, ndim=2)
    rows = meta["horizon"]
    _require(a.shape == (rows, meta["action_dim"]),
             f"reply.actions: expected {(rows, meta['action_dim'])}, got {a.shape}")
    _require(isinstance(r["routing"], list) and all(isinstance(x, dict) for x in r["routing"]),
             "reply.routing: must be a list of per-layer mappings")
    t = _mapping(r["timing"], "reply.timing")
    _require(all(type(v) in (int, float) for v in t.values()), "reply.timing: not numbers")
    return r


def encode_error(message: str) -> bytes:
    return encode({"v": VERSION, "error": message[:500]})


def decode_error(data: bytes) -> str | None:
    """The server's error message, or None when the error is not one of ours."""
    try:
        tree = decode(data)
    except DecodeError:
        return None
    msg = tree.get("error") if isinstance(tree, dict) else None
    return msg if isinstance(msg, str) else None


# -- helpers ----------------------------------------------------------------------------


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise DecodeError(message)


def _mapping(x: Any, what: str) -> dict:
    _require(isinstance(x, dict), f"{what}: must be a mapping")
    _require(all(_is_name(k) for k in x), f"{what}: keys must be short names")
    return x


def _is_name(x: Any) -> bool:
    return isinstance(x, str) and 0 < len(x) <= MAX_NAME_CHARS


def _array(x: Any, what: str, dtype: type, ndim: int) -> np.ndarray:
    # Messages are formatted only on failure: this runs for every frame of every request.
    if not isinstance(x, np.ndarray):
        raise DecodeError(f"{what}: must be an array")
    if x.dtype != dtype:
        raise DecodeError(f"{what}: dtype {x.dtype}, expected {np.dtype(dtype)}")
    if x.ndim != ndim:
        raise DecodeError(f"{what}: {x.ndim} dimensions, expected {ndim}")
    return x


def _plain(x: Any) -> Any:
    if isinstance(x, (tuple, list)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x
