"""Messages on the bus: plain data plus numpy arrays, in one frame. No pickle.

A frame is `MAGIC | u32 header length | JSON header | padding | array bytes`. The
header holds the message tree (dicts, lists, str, int, float, bool, None) with every
array replaced by `{"$nd": i}`, and the list of arrays as `[dtype, shape]`. Array
offsets are not sent: they follow from dtypes and shapes (each array starts on a
16-byte boundary), so a frame whose length does not match its header exactly is
rejected instead of being read past its end.

Decoding is strict and never trusts the sender: anything malformed, truncated or
oversized is a `DecodeError` with one line saying what was wrong.
"""

from __future__ import annotations

import json
import math
import struct
from typing import Any

import numpy as np

MAGIC = b"CVA\x01"  # format version 1
ALIGN = 16
MAX_HEADER_BYTES = 256 * 1024
MAX_ARRAYS = 512
MAX_NDIM = 6
MAX_DIM = 1 << 20
MAX_DEPTH = 16  # nesting of the message tree

# Fixed little-endian spellings: the only dtypes a frame may carry.
DTYPES = {
    "|b1": np.dtype(np.bool_),
    "|u1": np.dtype(np.uint8),
    "|i1": np.dtype(np.int8),
    "<u2": np.dtype("<u2"),
    "<i2": np.dtype("<i2"),
    "<u4": np.dtype("<u4"),
    "<i4": np.dtype("<i4"),
    "<i8": np.dtype("<i8"),
    "<f2": np.dtype("<f2"),
    "<f4": np.dtype("<f4"),
    "<f8": np.dtype("<f8"),
}
_NAMES = {dt: name for name, dt in DTYPES.items()}
_PREFIX = struct.Struct("<4sI")
_ND = "$nd"
_ZEROS = bytes(ALIGN)


class DecodeError(ValueError):
    """A frame that cannot be trusted: malformed, truncated, or of the wrong kind."""


def _pad(n: int) -> int:
    return -n % ALIGN


def encode(tree: Any) -> bytes:
    """One frame from a message tree. Arrays travel as raw bytes; numpy scalars as numbers."""
    arrays: list[np.ndarray] = []
    skeleton = _strip(tree, arrays, 0)
    specs = []
    for a in arrays:
        specs.append([_NAMES[a.dtype], list(a.shape)])
    header = json.dumps(
        {"tree": skeleton, "arrays": specs}, separators=(",", ":"), allow_nan=False
    ).encode()
    if len(header) > MAX_HEADER_BYTES:
        raise ValueError(f"message header is {len(header)} bytes, over {MAX_HEADER_BYTES}")
    parts: list[Any] = [_PREFIX.pack(MAGIC, len(header)), header]
    at = _PREFIX.size + len(header)
    for a in arrays:
        if pad := _pad(at):
            parts.append(_ZEROS[:pad])
            at += pad
        parts.append(a.data if a.ndim else a.tobytes())  # a C-contiguous array's own buffer
        at += a.nbytes
    return b"".join(parts)  # the one copy of the payload


def _strip(node: Any, arrays: list[np.ndarray], depth: int) -> Any:
    if depth > MAX_DEPTH:
        raise ValueError(f"message nests deeper than {MAX_DEPTH} levels")
    if isinstance(node, np.ndarray):
        dt = node.dtype.newbyteorder("<") if node.dtype.byteorder == ">" else node.dtype
        if dt not in _NAMES:
            raise ValueError(f"arrays of dtype {node.dtype} cannot be sent: use one of "
                             f"{', '.join(str(d) for d in DTYPES.values())}")
        if node.dtype != dt or not node.flags.c_contiguous:
            node = np.require(node, dtype=dt, requirements="C")
        arrays.append(node)
        return {_ND: len(arrays) - 1}
    if isinstance(node, dict):
        out = {}
        for k, v in node.items():
            if not isinstance(k, str):
                raise ValueError(f"message keys must be strings, got {k!r}")
            if k == _ND:
                raise ValueError(f"'{_ND}' is a reserved message key")
            out[k] = _strip(v, arrays, depth + 1)
        return out
    if isinstance(node, (list, tuple)):
        return [_strip(v, arrays, depth + 1) for v in node]
    if isinstance(node, np.generic):
        return node.item()
    if node is None or isinstance(node, (bool, int, str)):
        return node
    if isinstance(node, float):
        if not math.isfinite(node):
            raise ValueError("a plain number in a message must be finite (send arrays for NaN)")
        return node
    raise ValueError(f"a {type(node).__name__} cannot be sent in a message")


def decode(data: bytes | bytearray | memoryview) -> Any:
    """The message tree of a frame; arrays are read-only views into `data`."""
    buf = memoryview(data).cast("B")
    if len(buf) < _PREFIX.size:
        raise DecodeError(f"frame of {len(buf)} bytes is shorter than its prefix")
    magic, hlen = _PREFIX.unpack_from(buf)
    if magic != MAGIC:
        raise DecodeError("not a stack message (bad magic or version)")
    if hlen > MAX_HEADER_BYTES or _PREFIX.size + hlen > len(buf):
        raise DecodeError(f"header length {hlen} does not fit a frame of {len(buf)} bytes")
    try:
        header = json.loads(
            bytes(buf[_PREFIX.size : _PREFIX.size + hlen]),
            parse_constant=_no_constant, parse_float=_finite_float, parse_int=_int64,
        )
    except DecodeError:
        raise
    except (ValueError, RecursionError) as e:  # JSONDecodeError and UnicodeDecodeError too
        raise DecodeError(f"header is not valid JSON: {e}") from None
    if not isinstance(header, dict) or set(header) != {"tree", "arrays"}:
        raise DecodeError("header must hold exactly 'tree' and 'arrays'")
    arrays = _arrays(header["arrays"], buf, _PREFIX.size + hlen)
    used: set[int] = set()
    tree = _fill(header["tree"], arrays, used, 0)
    if len(used) != len(arrays):
        raise DecodeError("frame carries arrays its message does not use")
    return tree


def _no_constant(name: str) -> Any:
    raise DecodeError(f"header holds {name}, which is not allowed")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e999 parses as inf: no NaN or Inf outside arrays
        raise DecodeError(f"header holds the number {text[:24]}, which is not finite")
    return value


def _int64(text: str) -> int:
    # Any larger integer is an attack on whoever does arithmetic with it (a 5000-digit
    # int makes json raise mid-parse, a 400-digit one overflows float()).
    if len(text) > 20 or not -(2**63) <= (value := int(text)) < 2**63:
        raise DecodeError(f"header holds the integer {text[:24]}..., outside 64 bits")
    return value


def _arrays(specs: Any, buf: memoryview, at: int) -> list[np.ndarray]:
    if not isinstance(specs, list) or len(specs) > MAX_ARRAYS:
        raise DecodeError(f"'arrays' must be a list of at most {MAX_ARRAYS} entries")
    out = []
    for i, spec in enumerate(specs):
        if not (isinstance(spec, list) and len(spec) == 2 and isinstance(spec[0], str)):
            raise DecodeError(f"array {i}: spec must be [dtype, shape]")
        dtype = DTYPES.get(spec[0])
        if dtype is None:
            raise DecodeError(f"array {i}: dtype '{spec[0][:16]}' is not allowed")
        shape = spec[1]
        if (
            not isinstance(shape, list)
            or len(shape) > MAX_NDIM
            or not all(type(d) is int and 0 <= d <= MAX_DIM for d in shape)
        ):
            raise DecodeError(f"array {i}: shape must be up to {MAX_NDIM} sizes in [0, {MAX_DIM}]")
        at += _pad(at)
        nbytes = math.prod(shape) * dtype.itemsize
        if at + nbytes > len(buf):
            raise DecodeError(f"frame is truncated: array {i} needs {nbytes} bytes at {at}, "
                              f"the frame has {len(buf)}")
        flat = np.frombuffer(buf[at : at + nbytes], dtype=dtype)
        out.append(flat.reshape(tuple(shape)))
        at += nbytes
    if at != len(buf):
        raise DecodeError(f"frame has {len(buf) - at} bytes beyond its last array")
    return out


def _fill(node: Any, arrays: list[np.ndarray], used: set[int], depth: int) -> Any:
    if depth > MAX_DEPTH:
        raise DecodeError(f"message nests deeper than {MAX_DEPTH} levels")
    if isinstance(node, dict):
        if _ND in node:
            i = node[_ND]
            if len(node) != 1 or type(i) is not int or not 0 <= i < len(arrays) or i in used:
                raise DecodeError("bad array reference in the message")
            used.add(i)
            return arrays[i]
        return {k: _fill(v, arrays, used, depth + 1) for k, v in node.items()}
    if isinstance(node, list):
        return [_fill(v, arrays, used, depth + 1) for v in node]
    return node
