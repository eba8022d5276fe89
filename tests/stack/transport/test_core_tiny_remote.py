"""core_tiny served by `serve_policy_main` in another process gives the very chunks the
local core_tiny gives, bit for bit, for the same seed (with and without depth and
real-time-chunking guidance), with its routing."""

from __future__ import annotations

import numpy as np

import policy
from stack.transport.client import connect_policy


def obs_for(p, seed: int, depth: bool = True) -> dict:
    rng = np.random.default_rng(seed)
    s = p.image_size
    return {
        "images": {c: rng.integers(0, 256, (s, s, 3), dtype=np.uint8) for c in p.cameras},
        "depth": {c: rng.uniform(0.3, 1.5, (s, s)).astype(np.float32) for c in p.cameras}
        if depth else {},
        "state": (rng.normal(size=14) * 0.1).astype(np.float32),
        "prompt": "fold the cloth",
    }


def test_core_tiny_remote_equals_local(served_core_tiny):
    local = policy.load("core_tiny", seed=0)
    # a generous deadline: the server's first chunk also warms torch up, on a busy machine
    with connect_policy(f"zenoh:{served_core_tiny}/core_tiny", timeout_s=30.0) as remote:
        assert (remote.horizon, remote.image_size, tuple(remote.cameras)) == (
            local.horizon, local.image_size, local.cameras)
        rows = local.horizon
        guide = {"actions": np.tile(np.linspace(-0.1, 0.1, 14, dtype=np.float32), (rows, 1)),
                 "weights": np.linspace(1, 0, rows).astype(np.float32), "max_weight": 5.0}
        for seed, z_mod, g, depth in [(0, 1, None, True), (3, 0, None, False), (5, 1, guide, True)]:
            obs = obs_for(local, seed, depth)
            want = local.infer(obs, z_mod=z_mod, seed=seed, guide=g)
            got = remote.infer(obs, z_mod=z_mod, seed=seed, guide=g)
            assert got["actions"].tobytes() == want["actions"].tobytes()
            assert len(got["routing"]) == len(want["routing"])
            for a, b in zip(got["routing"], want["routing"], strict=True):
                assert np.array_equal(a["selected"], b["selected"])
                assert np.array_equal(a["experts"], b["experts"])
            assert "policy_denoise_ms" in got["timing"]
        other = remote.infer(obs_for(local, 0), z_mod=1, seed=1)["actions"]
        assert not np.array_equal(other, local.infer(obs_for(local, 0), z_mod=1, seed=0)["actions"])
