"""The frame codec: lossless for what it may carry, strict about everything else."""

from __future__ import annotations

import contextlib
import json
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stack.transport import codec
from stack.transport.codec import DecodeError, decode, encode

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def sample_tree():
    rng = np.random.default_rng(0)
    return {
        "images": {"cam_high": rng.integers(0, 256, (4, 5, 3), dtype=np.uint8)},
        "depth": {"cam_high": rng.uniform(0, 2, (4, 5)).astype(np.float32)},
        "state": rng.normal(size=14).astype(np.float32),
        "list": [1, 2.5, "x", None, True, np.arange(3, dtype=np.int64)],
        "scalar": np.array(3.25),
        "empty": np.zeros((0, 7), np.uint16),
    }


def assert_same(a, b):
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()
    elif isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=False):
            assert_same(x, y)
    else:
        assert a == b and type(a) is type(b)


def test_round_trip_is_bit_exact():
    tree = sample_tree()
    assert_same(tree, decode(encode(tree)))


def test_nan_and_inf_survive_inside_arrays():
    a = np.array([np.nan, np.inf, -0.0, 1e-45], np.float32)
    b = decode(encode({"a": a}))["a"]
    assert a.tobytes() == b.tobytes()


def test_views_and_big_endian_arrays_are_sent_as_values():
    base = np.arange(24, dtype=">f8").reshape(4, 6)
    out = decode(encode({"a": base[:, ::2]}))["a"]
    assert out.dtype == np.dtype("<f8") and np.array_equal(out, base[:, ::2])


@pytest.mark.parametrize(
    "bad",
    [
        {"a": np.array(["text"])},  # unicode dtype
        {"a": np.array([object()], dtype=object)},
        {"a": np.zeros(2, np.complex64)},
        {1: "non-string key"},
        {"$nd": 0},
        {"a": float("nan")},
        {"a": {1, 2}},
    ],
)
def test_encode_refuses_what_cannot_travel(bad):
    with pytest.raises(ValueError):
        encode(bad)


def test_every_truncation_is_rejected():
    frame = encode(sample_tree())
    for n in range(len(frame)):
        with pytest.raises(DecodeError):
            decode(frame[:n])


def test_extra_bytes_are_rejected():
    with pytest.raises(DecodeError, match="beyond its last array"):
        decode(encode(sample_tree()) + b"\0")


def _frame(header: dict, body: bytes = b"") -> bytes:
    h = json.dumps(header).encode()
    pad = -(8 + len(h)) % 16
    return struct.pack("<4sI", codec.MAGIC, len(h)) + h + bytes(pad if body else 0) + body


@pytest.mark.parametrize(
    "header, body, match",
    [
        ({"tree": {"$nd": 0}, "arrays": [["<c8", [2]]]}, bytes(16), "not allowed"),
        ({"tree": {"$nd": 0}, "arrays": [["|O", [1]]]}, bytes(8), "not allowed"),
        ({"tree": {"$nd": 0}, "arrays": [["<f4", [-1]]]}, b"", "shape"),
        ({"tree": {"$nd": 0}, "arrays": [["<f4", [2.5]]]}, b"", "shape"),
        ({"tree": {"$nd": 0}, "arrays": [["<f4", [1] * 9]]}, b"", "shape"),
        ({"tree": {"$nd": 0}, "arrays": [["<f4", [1 << 20, 1 << 20]]]}, bytes(16), "truncated"),
        ({"tree": {"$nd": 1}, "arrays": [["|u1", [1]]]}, bytes(1), "bad array reference"),
        ({"tree": [{"$nd": 0}, {"$nd": 0}], "arrays": [["|u1", [1]]]}, bytes(1), "reference"),
        ({"tree": 1, "arrays": [["|u1", [1]]]}, bytes(1), "does not use"),
        ({"tree": 1}, b"", "exactly"),
        ({"tree": 1, "arrays": {}}, b"", "list"),
        ({"tree": {"$nd": "0"}, "arrays": [["|u1", [1]]]}, bytes(1), "reference"),
    ],
)
def test_header_lies_are_rejected(header, body, match):
    with pytest.raises(DecodeError, match=match):
        decode(_frame(header, body))


def test_bad_magic_json_and_constants_are_rejected():
    frame = encode({"x": 1})
    with pytest.raises(DecodeError, match="magic"):
        decode(b"XXXX" + frame[4:])
    bad_json = struct.pack("<4sI", codec.MAGIC, 5) + b"{nope"
    with pytest.raises(DecodeError, match="JSON"):
        decode(bad_json)
    nan = b'{"tree": NaN, "arrays": []}'
    with pytest.raises(DecodeError, match="NaN"):
        decode(struct.pack("<4sI", codec.MAGIC, len(nan)) + nan)
    deep = ("[" * 5000 + "]" * 5000).encode()
    with pytest.raises(DecodeError):
        decode(struct.pack("<4sI", codec.MAGIC, len(deep)) + deep)


def test_huge_header_length_is_rejected_without_reading():
    with pytest.raises(DecodeError, match="header length"):
        decode(struct.pack("<4sI", codec.MAGIC, 2**32 - 1) + b"{}")


@FUZZ
@given(st.binary(max_size=512))
def test_random_bytes_never_crash(data):
    with contextlib.suppress(DecodeError):
        decode(data)


@FUZZ
@given(st.data())
def test_corrupted_frames_never_crash(data):
    frame = bytearray(encode(sample_tree()))
    for _ in range(data.draw(st.integers(1, 8))):
        i = data.draw(st.integers(0, len(frame) - 1))
        frame[i] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(frame)))
    with contextlib.suppress(DecodeError):
        decode(bytes(frame[:cut]))


@FUZZ
@given(st.data())
def test_corrupted_headers_never_crash(data):
    # Corrupt the JSON text itself (the bytes an attacker would aim at), keeping its length.
    frame = bytearray(encode(sample_tree()))
    hlen = struct.unpack_from("<I", frame, 4)[0]
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(8, 8 + hlen - 1))
        frame[i] = data.draw(st.sampled_from(b'{}[]":,0123456789-e.tfnu"$ab'))
    with contextlib.suppress(DecodeError):
        decode(bytes(frame))
