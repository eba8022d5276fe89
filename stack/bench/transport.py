"""`stack bench transport`: a full observation to a policy in another process and its
chunk back, transport only, over zenoh and, side by side, over openpi's websocket +
msgpack protocol (the client and server of `--policy openpi:` and `stack serve-policy
--protocol openpi`, so the openpi figure includes their frame transposes).

The observation is what the stack sends: 3 RGB (uint8 224 x 224 x 3) and 3 depth
(float32 224 x 224) frames, the 14-joint state and a prompt, about 1.05 MB. The served
policy is an echo of the right shape (a chunk built from the state, two layers of
routing), so inference costs nothing and the figure is encoding, the link and decoding
on both sides. Both servers run in child processes of their own; the two protocols are
measured in alternating blocks so that load on the machine hits both alike.
"""

from __future__ import annotations

import multiprocessing as mp
import socket
import time
from typing import Any

import numpy as np

from robots.aloha.description import CAMERAS

SIDE = 224
HORIZON = 17  # rows of a chunk (H + 1), as on the policy face
WARMUP = 30
BLOCK = 50
BLOCKS = 6  # per protocol: 300 round trips each


class EchoPolicy:
    """A policy face whose chunk is the state repeated: zero inference time."""

    cameras = list(CAMERAS)
    image_size = SIDE
    action_dim = state_dim = 14
    horizon = HORIZON
    uses_depth = True
    supports_guidance = False
    num_action_tokens = capacity_ratio = None
    name = "echo"

    def infer(self, obs: dict, z_mod: int = 1, seed: int = 0, guide: dict | None = None) -> dict:
        state = np.asarray(obs["state"], dtype=np.float32)
        actions = np.broadcast_to(state, (HORIZON, 14)).copy()
        routing = [
            {"layer": i, "selected": np.arange(8, dtype=np.int64),
             "experts": np.zeros(8, dtype=np.int64), "n_general": 8, "n_modality": 4}
            for i in range(2)
        ]
        return {"actions": actions, "routing": routing}


def full_observation(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "images": {c: rng.integers(0, 256, (SIDE, SIDE, 3), dtype=np.uint8) for c in CAMERAS},
        "depth": {c: rng.uniform(0.2, 2.0, (SIDE, SIDE)).astype(np.float32) for c in CAMERAS},
        "state": rng.normal(size=14).astype(np.float32),
        "prompt": "fold the cloth in half",
    }


def _payload_bytes(obs: dict) -> int:
    return sum(a.nbytes for a in obs["images"].values()) + sum(
        a.nbytes for a in obs["depth"].values()
    ) + obs["state"].nbytes


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _zenoh_server(endpoint: str, ready: Any, stop: Any) -> None:
    from stack.transport.server import serve_policy

    server = serve_policy(EchoPolicy(), endpoint, "echo")
    ready.put(endpoint)
    stop.wait()
    server.close()


def _openpi_server(ready: Any, stop: Any) -> None:
    """What `stack serve-policy --protocol openpi` runs, serving the echo."""
    from stack.transport.messages import policy_meta
    from stack.transport.openpi_client import SERVER
    from stack.transport.openpi_server import OpenpiPolicyServer

    policy = EchoPolicy()
    server = OpenpiPolicyServer(policy, metadata={**policy_meta(policy, "echo"), "server": SERVER})
    ready.put(server.port)
    stop.wait()
    server.close()


def _percentiles(ms: list[float]) -> tuple[float, float]:
    a = np.asarray(ms)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def _time_trips(trips: dict, expected: np.ndarray, blocks: int, block: int,
                warmup: int) -> dict[str, list[float]]:
    """Round-trip times (ms) of each protocol, interleaved in blocks so that both see the
    same machine; each warmed up and checked to give the chunk back unchanged."""
    times: dict[str, list[float]] = {name: [] for name in trips}
    for name, trip in trips.items():
        got = None
        for _ in range(warmup):
            got = trip()
        if got is None or not np.array_equal(got, expected):
            raise RuntimeError(f"{name} round trip changed the chunk")
    for _ in range(blocks):
        for name, trip in trips.items():
            for _ in range(block):
                t0 = time.perf_counter()
                trip()
                times[name].append((time.perf_counter() - t0) * 1e3)
    return times


def run(blocks: int = BLOCKS, block: int = BLOCK, warmup: int = WARMUP) -> dict:
    """`stack bench transport --json`: p50/p99 of both protocols (ms), measured here."""
    from stack.transport.client import connect_policy
    from stack.transport.openpi_client import connect_openpi

    ctx = mp.get_context("spawn")
    ready, stop = ctx.Queue(), ctx.Event()
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    procs = [
        ctx.Process(target=_zenoh_server, args=(endpoint, ready, stop), daemon=True),
        ctx.Process(target=_openpi_server, args=(ready, stop), daemon=True),
    ]
    for p in procs:
        p.start()
    try:
        answers = [ready.get(timeout=60) for _ in procs]
        ws_port = next(a for a in answers if isinstance(a, int))
        remote = connect_policy(f"zenoh:{endpoint}/echo", timeout_s=2.0)
        ws = connect_openpi(f"openpi:ws://127.0.0.1:{ws_port}", timeout_s=2.0)
        obs = full_observation()
        expected = EchoPolicy().infer(obs)["actions"]

        def zenoh_trip() -> np.ndarray:
            return remote.infer(obs, z_mod=1, seed=0)["actions"]

        def openpi_trip() -> np.ndarray:
            return ws.infer(obs, z_mod=1, seed=0)["actions"]

        times = _time_trips({"zenoh": zenoh_trip, "openpi": openpi_trip}, expected, blocks,
                            block, warmup)
        remote.close()
        ws.close()
    finally:
        stop.set()
        for p in procs:
            p.join(timeout=10)
            if p.is_alive():
                p.terminate()
    z50, z99 = _percentiles(times["zenoh"])
    w50, w99 = _percentiles(times["openpi"])
    return {  # each zenoh figure beside openpi's
        "round_trip_ms_p50": round(z50, 3),
        "openpi_round_trip_ms_p50": round(w50, 3),
        "round_trip_ms_p99": round(z99, 3),
        "openpi_round_trip_ms_p99": round(w99, 3),
        "payload_bytes": _payload_bytes(obs),
        "round_trips": len(times["zenoh"]),
        "goal_p50_ms": 1.0,
        "limit_ms": 2.0,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run()))
