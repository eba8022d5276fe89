"""openpi's wire codec: msgpack frames with numpy arrays as `{"__ndarray__": True,
"data", "dtype", "shape"}` (and scalars as `{"__npgeneric__": True, "data", "dtype"}`).

We speak it with msgpack directly rather than importing openpi-client, which pins
numpy < 2 where rerun needs numpy >= 2 (DESIGN.md section 14); only numeric dtypes
are accepted, so a frame can never build object arrays. The protocol around it is
openpi_server.py and openpi_client.py.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np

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
    if b"__npgeneric__" in obj:  # openpi-client packs numpy scalars so
        dt = DTYPES.get(obj.get(b"dtype")) if isinstance(obj.get(b"dtype"), str) else None
        if dt is None or not isinstance(obj.get(b"data"), int | float | bool):
            raise ValueError(f"scalar of dtype {obj.get(b'dtype')!r}: only numeric ones")
        return dt.type(obj[b"data"])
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
