"""Hostile bytes on the policy protocol: the server keeps serving, the client raises only
the errors the run loop handles, and nothing builds arrays it should not."""

from __future__ import annotations

import struct
import threading
import time

import msgpack
import numpy as np
import pytest
from toy_policy import ToyPolicy

from stack.errors import UserError
from stack.transport import codec
from stack.transport.client import RemotePolicyError, connect_policy
from stack.transport.codec import DecodeError
from stack.transport.messages import check_meta, encode_request
from stack.transport.msgpack_ws import packb, unpackb
from stack.transport.server import QUEUE_DEPTH, serve_policy
from stack.transport.session import load_config, open_session

OBS = {"images": {}, "depth": {}, "state": np.zeros(14, np.float32), "prompt": ""}
META = {"v": 1, "name": "fake", "cameras": ["cam_high"], "image_size": 96, "action_dim": 14,
        "state_dim": 14, "horizon": 9, "supports_guidance": False, "fingerprint": "fp"}


def frame(header: bytes) -> bytes:
    return codec.MAGIC + struct.pack("<I", len(header)) + header


# A 5000-digit integer makes json raise a plain ValueError mid-parse; 1e999 parses as inf.
INT_BOMB = frame(b'{"tree":' + b"9" * 5000 + b',"arrays":[]}')


@pytest.mark.parametrize("header", [
    b'{"tree":' + b"9" * 5000 + b',"arrays":[]}',
    b'{"tree":' + b"9" * 400 + b',"arrays":[]}',
    b'{"tree":1e999,"arrays":[]}',
])
def test_numbers_outside_64_bits_or_finite_are_decode_errors(header):
    with pytest.raises(DecodeError):
        codec.decode(frame(header))


def test_server_answers_a_bomb_and_keeps_serving(endpoint):
    with serve_policy(ToyPolicy(), endpoint, "toy") as srv, \
            open_session(load_config(), listen=[], connect=[endpoint]) as s:
        time.sleep(0.3)

        def ask(payload: bytes):
            (reply,) = list(s.get("policy/toy/infer", payload=payload, timeout=5.0))
            return reply

        assert ask(encode_request(1, OBS, 0, 0, None)).ok is not None
        assert ask(INT_BOMB).err is not None
        huge = encode_request(2, OBS, 0, 0, {"actions": np.zeros((9, 14), np.float32),
                                              "weights": np.ones(9, np.float32),
                                              "max_weight": 10**19})
        assert ask(huge).err is not None  # outside 64 bits: refused, not an OverflowError
        assert ask(encode_request(3, OBS, 0, 0, None)).ok is not None  # still serving
        assert srv.stats["rejected"] == 2 and srv.stats["served"] == 2
        assert srv._worker.is_alive()


def test_close_returns_with_a_full_queue(endpoint):
    release = threading.Event()

    class Stuck(ToyPolicy):
        def infer(self, obs, z_mod=1, seed=0, guide=None):
            release.wait(10)
            return super().infer(obs, z_mod, seed, guide)

    srv = serve_policy(Stuck(), endpoint, "stuck")
    with open_session(load_config(), listen=[], connect=[endpoint]) as s:
        time.sleep(0.3)
        pending = [s.get("policy/stuck/infer", payload=encode_request(i, OBS, 0, 0, None),
                         timeout=20) for i in range(QUEUE_DEPTH + 2)]
        time.sleep(0.5)
        closer = threading.Thread(target=srv.close)
        closer.start()
        release.set()  # the worker finishes its one chunk; the waiting ones are told
        closer.join(10)
        assert not closer.is_alive()
        assert len(pending) == QUEUE_DEPTH + 2


@pytest.fixture
def fake_server(endpoint):
    """A queryable of our own on the policy's keys, answering what a test tells it."""
    answers = {"meta": codec.encode(META), "infer": None}
    with open_session(load_config(), listen=[endpoint]) as srv:
        srv.declare_queryable("policy/fake/meta",
                              lambda q: q.reply("policy/fake/meta", answers["meta"]))
        srv.declare_queryable("policy/fake/infer",
                              lambda q: q.reply("policy/fake/infer", answers["infer"]))
        yield endpoint, answers


def test_a_bad_reply_is_a_remote_policy_error(fake_server):
    endpoint, answers = fake_server
    answers["infer"] = INT_BOMB
    with connect_policy(f"zenoh:{endpoint}/fake", timeout_s=2.0) as remote, \
            pytest.raises(RemotePolicyError, match="bad reply"):
        remote.infer(OBS, z_mod=0)


@pytest.mark.parametrize("meta, says", [
    ({**META, "name": "other"}, "it calls itself 'other'"),
    ({**META, "image_size": "abc"}, "'image_size' must be a whole number"),
    ({**META, "v": 2}, "protocol version 2"),
])
def test_an_unusable_meta_is_one_clear_error(fake_server, meta, says):
    endpoint, answers = fake_server
    answers["meta"] = codec.encode(meta)
    with pytest.raises(UserError, match=says):
        connect_policy(f"zenoh:{endpoint}/fake", timeout_s=1.0)


def test_check_meta_bounds_the_image_size():
    for size in (0, 10**6, 9.5, True):
        with pytest.raises(DecodeError, match="image_size"):
            check_meta({**META, "image_size": size})
    assert check_meta(META)["image_size"] == 96


def test_openpi_frames_take_numeric_arrays_only():
    a = np.arange(6, dtype=np.float32).reshape(2, 3)
    np.testing.assert_array_equal(unpackb(packb({"a": a}))["a"], a)
    for dtype, data, shape in (("|O", b"A" * 8, [1]), ("<f4", b"A" * 8, [3]),
                               ("<f4", b"A" * 8, [-2])):
        bad = msgpack.packb({b"__ndarray__": True, b"data": data, b"dtype": dtype,
                             b"shape": shape})
        with pytest.raises(ValueError):
            unpackb(bad)
