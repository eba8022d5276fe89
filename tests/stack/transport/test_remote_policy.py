"""A policy served by another process behaves like the local one: same chunks for the
same seed, a deadline on every request, and it comes back after a server restart."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from toy_policy import ToyPolicy, observation

from stack.errors import UserError
from stack.transport import keys
from stack.transport.client import (
    PolicyTimeout,
    PolicyUnreachable,
    RemotePolicyError,
    connect_policy,
    parse_spec,
)
from stack.transport.codec import decode
from stack.transport.messages import check_meta
from stack.transport.server import policy_name, serve_policy
from stack.transport.session import load_config, open_session


def test_remote_chunks_are_bit_identical_to_local(endpoint, server_process):
    server_process(endpoint).start()
    local = ToyPolicy()
    with connect_policy(f"zenoh:{endpoint}", timeout_s=5.0) as remote:
        assert (remote.name, remote.horizon, remote.action_dim) == ("toy", 9, 14)
        assert remote.cameras == local.cameras and remote.image_size == 32
        assert remote.supports_guidance and remote.capacity_ratio == 0.5
        guide = {"actions": np.full((9, 14), 0.3, np.float32),
                 "weights": np.linspace(1, 0, 9).astype(np.float32), "max_weight": 0.8}
        for seed, z_mod, g, depth in [(0, 1, None, True), (5, 0, None, True),
                                      (9, 1, guide, True), (3, 0, None, False)]:
            obs = observation(seed, with_depth=depth)
            want = local.infer(obs, z_mod=z_mod, seed=seed, guide=g)
            got = remote.infer(obs, z_mod=z_mod, seed=seed, guide=g)
            assert got["actions"].dtype == np.float32
            assert got["actions"].tobytes() == want["actions"].tobytes()
            for a, b in zip(got["routing"], want["routing"], strict=True):
                assert a["layer"] == b["layer"] and np.array_equal(a["experts"], b["experts"])
            assert got["timing"]["round_trip_ms"] > 0 and "server_infer_ms" in got["timing"]
        # the chunk depends on the seed and the observation (the test above can fail)
        a = remote.infer(observation(0), seed=0)["actions"]
        assert not np.array_equal(a, remote.infer(observation(0), seed=1)["actions"])
        assert not np.array_equal(a, remote.infer(observation(1), seed=0)["actions"])
        got["actions"][0, 0] = 1.0  # the executor owns (and may edit) its chunk


def test_late_reply_is_a_timeout_not_a_hang(endpoint, server_process):
    server_process(endpoint, "--delay", "1.5").start()
    with connect_policy(f"zenoh:{endpoint}/toy", timeout_s=0.3) as remote:
        t0 = time.monotonic()
        with pytest.raises(PolicyTimeout, match="within 0.3 s"):
            remote.infer(observation())
        assert time.monotonic() - t0 < 1.0
        assert remote.stats["timeout"] == 1


def test_inference_does_not_block_the_server(endpoint):
    """While a slow chunk is computed, the server still answers its meta query."""
    from serve_toy import SlowPolicy

    cfg = load_config()
    with serve_policy(SlowPolicy(7, 1.0), endpoint, "slow", cfg), \
            connect_policy(f"zenoh:{endpoint}/slow", timeout_s=3.0) as remote:
        worker = threading.Thread(target=remote.infer, args=(observation(),))
        worker.start()
        time.sleep(0.2)  # the chunk is being computed now
        with open_session(cfg, listen=[], connect=[endpoint]) as probe:
            t0 = time.monotonic()
            replies = list(probe.get(keys.policy_meta("slow"), timeout=2.0))
            answered_in = time.monotonic() - t0
        worker.join()
        assert len(replies) == 1 and replies[0].ok is not None
        meta = check_meta(decode(replies[0].ok.payload.to_bytes()))
        assert (meta["name"], meta["horizon"]) == ("slow", SlowPolicy(7, 0).horizon)
        assert answered_in < 0.5


def test_killed_server_times_out_then_resumes(endpoint, server_process):
    sp = server_process(endpoint).start()
    obs = observation(2)
    with connect_policy(f"zenoh:{endpoint}", timeout_s=0.5) as remote:
        before = remote.infer(obs, seed=4)["actions"]
        sp.kill()
        t0 = time.monotonic()
        with pytest.raises(PolicyTimeout):  # unreachable is the same case for the loop
            remote.infer(obs, seed=4)
        assert time.monotonic() - t0 < 1.0
        sp.start()
        deadline, after = time.monotonic() + 10.0, None
        while after is None and time.monotonic() < deadline:
            try:
                after = remote.infer(obs, seed=4)["actions"]
            except PolicyTimeout:
                time.sleep(0.1)
        assert after is not None, "the client did not reconnect within 10 s"
        assert after.tobytes() == before.tobytes()
        assert remote.stats["unreachable"] + remote.stats["timeout"] >= 1


def test_restart_with_another_policy_is_refused(endpoint, server_process):
    sp = server_process(endpoint).start()
    with connect_policy(f"zenoh:{endpoint}/toy", timeout_s=1.0) as remote:
        remote.infer(observation())
        sp.kill()
        sp.start("--weights-seed", "8")
        deadline, error = time.monotonic() + 10.0, None
        while error is None and time.monotonic() < deadline:
            try:
                remote.infer(observation())
            except PolicyUnreachable:
                time.sleep(0.1)
            except RemotePolicyError as e:
                error = e
        assert error is not None and "different" in str(error)


def test_bad_requests_are_rejected_counted_and_survived(endpoint):
    cfg = load_config()
    with serve_policy(ToyPolicy(), endpoint, "toy", cfg) as server, \
            open_session(cfg, listen=[], connect=[endpoint]) as raw, \
            connect_policy(f"zenoh:{endpoint}/toy", timeout_s=2.0) as remote:
        for payload in (b"", b"garbage", b"CVA\x01\xff\xff\xff\xff"):
            replies = list(raw.get(keys.policy_infer("toy"), payload=payload, timeout=2.0))
            assert replies and replies[0].err is not None
        wrong = observation()
        wrong["state"] = wrong["state"].astype(np.float64)
        with pytest.raises(RemotePolicyError, match="obs.state: dtype float64"):
            remote.infer(wrong)
        assert server.stats["rejected"] == 4 and server.stats["served"] == 0
        remote.infer(observation())  # still serving
        assert server.stats["served"] == 1


def test_a_policy_that_raises_is_reported_not_fatal(endpoint):
    class Broken(ToyPolicy):
        def infer(self, obs, z_mod=1, seed=0, guide=None):
            raise RuntimeError("weights went missing")

    with serve_policy(Broken(), endpoint, "broken") as server, \
            connect_policy(f"zenoh:{endpoint}/broken", timeout_s=2.0) as remote:
        with pytest.raises(RemotePolicyError, match="weights went missing"):
            remote.infer(observation())
        assert server.stats["failed"] == 1


def test_connect_errors_are_one_clear_line(endpoint):
    t0 = time.monotonic()
    with pytest.raises(UserError, match="no policy server answers at .*stack serve-policy"):
        connect_policy(f"zenoh:{endpoint}", timeout_s=0.5)
    assert time.monotonic() - t0 < 5.0
    for spec in ("zenoh:", "zenoh:localhost", "zenoh:tcp/127.0.0.1", "zenoh:tcp/1.2.3.4:99999",
                 "zenoh:tcp/127.0.0.1:7447/a*b", "zenoh:ftp/127.0.0.1:21"):
        with pytest.raises(UserError) as e:
            connect_policy(spec, timeout_s=0.5)
        assert "\n" not in str(e.value)


def test_several_policies_on_one_endpoint_need_a_name(endpoint):
    cfg = load_config()
    with serve_policy(ToyPolicy(), endpoint, "toy", cfg) as first, PolicyOnSession(first, "other"):
        with pytest.raises(UserError, match="several policies .*other, toy"):
            connect_policy(f"zenoh:{endpoint}", timeout_s=1.0)
        with connect_policy(f"zenoh:{endpoint}/other", timeout_s=1.0) as remote:
            assert remote.name == "other"


class PolicyOnSession:
    """A second policy served on the first server's session."""

    def __init__(self, first, name):
        from stack.transport.server import PolicyServer

        self.server = PolicyServer(ToyPolicy(), name, first._session, owns_session=False)

    def __enter__(self):
        return self.server

    def __exit__(self, *exc):
        self.server.close()


def test_spec_parsing_and_names():
    assert parse_spec("zenoh:tcp/127.0.0.1:17447") == ("tcp/127.0.0.1:17447", None)
    assert parse_spec("zenoh:tls/robot.local:17447/core_tiny") == (
        "tls/robot.local:17447", "core_tiny")
    assert parse_spec("zenoh:tcp/[::1]:17447/p") == ("tcp/[::1]:17447", "p")
    assert policy_name("runs/ckpt/fold v2.safetensors") == "fold_v2"
    assert policy_name("core_tiny") == "core_tiny"
    with pytest.raises(UserError, match="policy name"):
        serve_policy(ToyPolicy(), "tcp/127.0.0.1:1", "a/b")
