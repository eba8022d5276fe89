"""`stack serve-policy --protocol openpi` driven by the real openpi-client package
(installed with --no-deps: it pins numpy < 2), chunk for chunk the zenoh path's; and
`--policy openpi:ws://...`, our client of such a server."""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from openpi_client.websocket_client_policy import WebsocketClientPolicy

from stack.cli import main
from stack.errors import UserError
from stack.setup import policies
from stack.transport.client import PolicyTimeout, RemotePolicyError, connect_policy
from stack.transport.messages import policy_meta
from stack.transport.openpi_client import SERVER, connect_openpi
from stack.transport.openpi_server import OpenpiPolicyServer
from tests.stack.transport.conftest import free_port
from tests.stack.transport.toy_policy import ToyPolicy

CALLS = 100


def serve(*argv: str) -> subprocess.Popen:
    """`stack serve-policy ...` in another process, once it says it serves."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "stack.cli", "serve-policy", *argv], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
        # bit-identical chunks need the same float summation order: one torch thread
        env={**os.environ, "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"})
    ready, _, _ = select.select([proc.stdout], [], [], 90)
    line = proc.stdout.readline() if ready else ""
    if not line.startswith("serving policy"):
        proc.kill()
        raise RuntimeError(line + proc.stderr.read())
    return proc


def stop(proc: subprocess.Popen) -> str:
    proc.terminate()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    return err


@pytest.fixture(scope="module")
def servers():
    zenoh = f"tcp/127.0.0.1:{free_port()}"
    ws_port = free_port()
    procs = [serve("--policy", "core_tiny", "--listen", zenoh),
             serve("--policy", "core_tiny", "--protocol", "openpi",
                   "--listen", f"127.0.0.1:{ws_port}")]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield f"zenoh:{zenoh}/core_tiny", f"ws://127.0.0.1:{ws_port}"
    finally:
        torch.set_num_threads(threads)
        errs = [stop(p) for p in procs]
    assert "1 bad requests rejected" in errs[1] and "chunks served" in errs[0], errs


def observation(i: int, size: int, cameras) -> tuple[dict, dict]:
    """The same observation as openpi sends it (channels first) and as the stack does."""
    rng = np.random.default_rng(i)
    hwc = {c: rng.integers(0, 256, (size, size, 3), dtype=np.uint8) for c in cameras}
    depth = {c: rng.uniform(0.3, 1.5, (size, size)).astype(np.float32) for c in cameras}
    state = (rng.normal(size=14) * 0.1).astype(np.float32)
    ours = {"images": hwc, "depth": depth, "state": state, "prompt": "fold the cloth"}
    openpi = {"state": state, "prompt": "fold the cloth",
              "images": {c: np.ascontiguousarray(f.transpose(2, 0, 1)) for c, f in hwc.items()}}
    return openpi, ours


def test_openpi_client_gets_the_zenoh_chunks(servers):
    zenoh_spec, url = servers
    client = WebsocketClientPolicy(url)  # openpi's own client, as its ALOHA runtime makes it
    meta = client.get_server_metadata()
    assert meta["server"] == SERVER and meta["horizon"] == 17 and meta["image_size"] == 96
    with connect_policy(zenoh_spec, timeout_s=30.0) as remote:
        for i in range(CALLS):
            openpi_obs, ours = observation(i, 96, meta["cameras"])
            if i % 2:  # ours: depth, z_mod and a seed ride along
                openpi_obs.update(depth=ours["depth"], z_mod=1, seed=i)
            got = client.infer(openpi_obs)
            want = remote.infer(ours, z_mod=i % 2, seed=i if i % 2 else 0)
            assert got["actions"].dtype == np.float32 and got["actions"].shape == (17, 14)
            assert got["actions"].tobytes() == want["actions"].tobytes(), i
            assert got["server_timing"]["infer_ms"] > 0
        with pytest.raises(RuntimeError, match="images lacks cam_high"):
            client.infer({"state": np.zeros(14), "images": {}, "prompt": "x"})
        assert client.infer(observation(0, 96, meta["cameras"])[0])["actions"].shape == (17, 14)


def test_our_openpi_client_policy(servers):
    zenoh_spec, url = servers
    p = policies.load(policies.choose(f"openpi:{url}", policies.SCRIPTED, "t"),
                      scripted_factory=None)
    assert (p.horizon, p.image_size, tuple(p.cameras), p.supports_guidance) == (
        17, 96, ("cam_high", "cam_left_wrist", "cam_right_wrist"), False)
    with connect_policy(zenoh_spec, timeout_s=30.0) as remote:
        for i, z_mod in ((0, 1), (1, 0)):
            _, obs = observation(i, 96, p.cameras)
            got, want = p.infer(obs, z_mod=z_mod, seed=7), remote.infer(obs, z_mod=z_mod, seed=7)
            assert got["actions"].tobytes() == want["actions"].tobytes()
            assert len(got["routing"]) == len(want["routing"]) > 0
    p.close()


class SlowToy(ToyPolicy):
    def __init__(self):
        super().__init__()
        self.delay_s = 0.0

    def infer(self, obs, z_mod=1, seed=0, guide=None):
        time.sleep(self.delay_s)
        return super().infer(obs, z_mod, seed, guide)


def test_a_late_chunk_is_a_timeout_and_the_next_one_reconnects():
    toy = SlowToy()
    meta = {**policy_meta(toy, "toy"), "server": SERVER}
    with OpenpiPolicyServer(toy, metadata=meta) as server:
        p = connect_openpi(f"openpi:ws://127.0.0.1:{server.port}", timeout_s=0.5)
        _, obs = observation(0, 32, toy.cameras)
        want = toy.infer(obs, z_mod=1, seed=3)["actions"]
        assert np.array_equal(p.infer(obs, z_mod=1, seed=3)["actions"], want)
        toy.delay_s = 1.0
        with pytest.raises(PolicyTimeout):
            p.infer(obs, z_mod=1, seed=3)
        toy.delay_s = 0.0
        time.sleep(1.0)  # the late chunk goes to the dropped connection, not to us
        assert np.array_equal(p.infer(obs, z_mod=1, seed=3)["actions"], want)
        with pytest.raises(RemotePolicyError, match="z_mod 1 with no depth"):
            p.infer({**obs, "depth": {}}, z_mod=1, seed=3)
        p.close()
        assert server.stats["served"] == 3 and server.stats["rejected"] == 1


def test_bad_addresses_are_one_line(capsys):
    port = free_port()  # nothing listens there
    with pytest.raises(UserError, match="no openpi policy server"):
        connect_openpi(f"openpi:ws://127.0.0.1:{port}", timeout_s=1.0)
    with pytest.raises(UserError, match="openpi:ws://HOST:PORT"):
        connect_openpi("openpi:127.0.0.1:8000")
    assert main(["serve-policy", "--policy", "core_tiny", "--protocol", "openpi",
                 "--listen", "0.0.0.0:8000"]) == 2
    assert "loopback only" in capsys.readouterr().err
