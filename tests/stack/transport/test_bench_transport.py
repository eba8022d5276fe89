"""`stack bench transport` runs both protocols against servers in other processes and
reports the contract's keys (a few round trips here: figures belong to the bench)."""

from __future__ import annotations

from stack.bench import transport


def test_bench_reports_both_protocols():
    out = transport.run(blocks=1, block=5, warmup=2)
    for key in ("round_trip_ms_p50", "round_trip_ms_p99", "openpi_round_trip_ms_p50",
                "openpi_round_trip_ms_p99"):
        assert out[key] > 0
    assert out["round_trip_ms_p99"] >= out["round_trip_ms_p50"]
    assert out["payload_bytes"] == 3 * 224 * 224 * 3 + 3 * 224 * 224 * 4 + 14 * 4
    assert out["round_trips"] == 5


def test_openpi_protocol_round_trips_arrays():
    import numpy as np

    from stack.transport.msgpack_ws import packb, unpackb

    obs = transport.full_observation()
    back = unpackb(packb(obs))
    assert np.array_equal(back["images"]["cam_high"], obs["images"]["cam_high"])
    assert back["depth"]["cam_high"].dtype == np.float32
