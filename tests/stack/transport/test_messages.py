"""Request and reply checks: the right message with the right dtypes and shapes, or a
DecodeError that names the field; fuzzed requests never get past as anything else."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from toy_policy import ToyPolicy, observation

from stack.transport.codec import DecodeError
from stack.transport.messages import (
    decode_reply,
    decode_request,
    encode_reply,
    encode_request,
    policy_meta,
)

META = policy_meta(ToyPolicy(), "toy")


def request(obs=None, z_mod=1, seed=0, guide=None, rid=1):
    return encode_request(rid, obs if obs is not None else observation(), z_mod, seed, guide)


def test_a_good_request_comes_back_whole():
    obs = observation(1)
    guide = {"actions": np.ones((9, 14), np.float32), "weights": np.ones(9, np.float32),
             "max_weight": 5, "frozen": 3}  # as the executor's RTC makes it
    r = decode_request(request(obs, 0, 42, guide, rid=7), META)
    assert (r["id"], r["z_mod"], r["seed"]) == (7, 0, 42)
    for cam, img in obs["images"].items():
        assert np.array_equal(r["obs"]["images"][cam], img)
    assert r["obs"]["prompt"] == obs["prompt"]
    assert (r["guide"]["max_weight"], r["guide"]["frozen"]) == (5, 3)


def _mutate(path, value):
    obs = observation()
    node = obs
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return obs


@pytest.mark.parametrize(
    "obs, match",
    [
        (_mutate(["images", "cam_high"], np.zeros((8, 8, 3), np.float32)), "dtype float32"),
        (_mutate(["images", "cam_high"], np.zeros((8, 8), np.uint8)), "dimensions"),
        (_mutate(["images", "cam_high"], np.zeros((8, 8, 4), np.uint8)), "H x W x 3"),
        (_mutate(["images", "cam_high"], np.zeros((0, 8, 3), np.uint8)), "size"),
        (_mutate(["images", "cam_top"], np.zeros((8, 8, 3), np.uint8)), "unknown camera"),
        (_mutate(["depth", "cam_high"], np.zeros((8, 8), np.float64)), "dtype float64"),
        (_mutate(["depth", "cam_high"], np.zeros((8, 8, 1), np.float32)), "dimensions"),
        (_mutate(["state"], np.zeros(13, np.float32)), "14 values"),
        (_mutate(["state"], np.zeros(14, np.float64)), "dtype"),
        (_mutate(["prompt"], 3), "prompt"),
        (_mutate(["prompt"], "x" * 5000), "prompt"),
    ],
)
def test_wrong_observations_are_named(obs, match):
    with pytest.raises(DecodeError, match=match):
        decode_request(request(obs), META)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"z_mod": 2}, "z_mod"),
        ({"seed": -1}, "seed"),
        ({"guide": {"actions": np.zeros((8, 14), np.float32), "weights": np.zeros(9, np.float32),
                    "max_weight": 1.0}}, "guide.actions"),
        ({"guide": {"actions": np.zeros((9, 14), np.float32), "weights": np.zeros(9, np.float64),
                    "max_weight": 1.0}}, "guide.weights"),
        ({"guide": {"actions": np.zeros((9, 14), np.float32), "weights": np.zeros(9, np.float32),
                    "max_weight": "big"}}, "max_weight"),
        ({"guide": {"actions": np.zeros((9, 14), np.float32)}}, "needs actions and weights"),
        ({"guide": {"actions": np.zeros((9, 14), np.float32), "weights": np.zeros(9, np.float32),
                    "extra": 1}}, "nothing else"),
        ({"guide": {"actions": np.zeros((9, 14), np.float32), "weights": np.zeros(9, np.float32),
                    "frozen": 10}}, "frozen"),
    ],
)
def test_wrong_request_fields_are_named(kwargs, match):
    with pytest.raises(DecodeError, match=match):
        decode_request(request(**kwargs), META)


def test_reply_checks_shape_and_request_id():
    out = ToyPolicy().infer(observation(), seed=1)
    frame = encode_reply(3, out, {"server_infer_ms": 1.0}, META["fingerprint"])
    assert np.array_equal(decode_reply(frame, META, 3)["actions"], out["actions"])
    with pytest.raises(DecodeError, match="answers request 3"):
        decode_reply(frame, META, 4)
    short = {**out, "actions": out["actions"][:-1]}
    with pytest.raises(DecodeError, match="reply.actions"):
        decode_reply(encode_reply(3, short, {}, META["fingerprint"]), META, 3)
    f64 = {**out, "actions": out["actions"].astype(np.float64)}
    with pytest.raises(DecodeError, match="dtype"):
        decode_reply(encode_reply(3, f64, {}, META["fingerprint"]), META, 3)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_fuzzed_requests_are_rejected_or_valid(data):
    frame = bytearray(request(observation(size=4)))
    for _ in range(data.draw(st.integers(1, 6))):
        i = data.draw(st.integers(0, len(frame) - 1))
        frame[i] = data.draw(st.integers(0, 255))
    try:
        r = decode_request(bytes(frame[: data.draw(st.integers(0, len(frame)))]), META)
    except DecodeError:
        return
    assert r["obs"]["state"].shape == (14,) and r["z_mod"] in (0, 1)
