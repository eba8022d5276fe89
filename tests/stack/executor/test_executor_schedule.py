"""Chunk scheduling and the latency model."""

from __future__ import annotations

import numpy as np
import pytest

from stack.executor import Executor, LatencyModel
from stack.executor.config import ExecutorConfig, LatencyConfig
from stack.executor.schedule import ChunkSchedule


def test_asks_every_replan_steps_and_never_while_a_request_is_in_flight():
    s = ChunkSchedule(replan=5, min_remaining=0)
    asked = []
    for step in range(22):
        if s.wants_chunk(step):
            asked.append(step)
            s.begin(step)
            s.arrived(step, step + 3, step + 16)  # usable 3 steps later, 17 actions
    assert asked == [0, 5, 10, 15, 20]
    s = ChunkSchedule(replan=2, min_remaining=0)
    s.begin(0, delay_steps=7)  # in flight, chunk not here yet
    assert not any(s.wants_chunk(k) for k in range(1, 6))
    s.arrived(0, 7, 16)
    assert not s.wants_chunk(6) and s.wants_chunk(7)


def test_an_answer_that_never_comes_is_given_up_after_delay_plus_replan():
    s = ChunkSchedule(replan=4, min_remaining=0)
    s.begin(0, delay_steps=3)
    assert [k for k in range(10) if s.wants_chunk(k)] == [7, 8, 9]


def test_asks_early_when_the_newest_chunk_runs_out():
    s = ChunkSchedule(replan=50, min_remaining=3)
    s.begin(0)
    s.arrived(0, 0, 9)  # covers steps 0..9
    assert [k for k in range(12) if s.wants_chunk(k)] == [8, 9, 10, 11]


def test_a_cancelled_request_lets_the_next_step_ask():
    s = ChunkSchedule(replan=10, min_remaining=0)
    s.begin(0)
    assert not s.wants_chunk(1)
    s.cancel()
    assert s.wants_chunk(1)


def test_latency_in_steps():
    lat = LatencyModel(LatencyConfig(seconds=0.1), control_dt=0.02)
    assert [lat.steps_for(x) for x in (0.0, 0.02, 0.021, 0.1, 0.3)] == [0, 1, 2, 5, 15]
    assert lat.planned_steps == 5 == lat.sample_steps()
    with pytest.raises(ValueError):
        lat.steps_for(float("nan"))


def test_simulated_jitter_is_deterministic_for_a_seed():
    cfg = LatencyConfig(seconds=0.1, jitter_s=0.2)
    m1, m2, m3 = (LatencyModel(cfg, 0.02, seed=s) for s in (7, 7, 8))
    s1 = [m1.sample_steps() for _ in range(30)]
    assert s1 == [m2.sample_steps() for _ in range(30)]
    assert s1 != [m3.sample_steps() for _ in range(30)]
    assert min(s1) >= 5 and max(s1) <= 15 and len(set(s1)) > 3


def test_auto_latency_is_the_median_of_warm_calls_not_the_cold_spike(monkeypatch):
    import stack.executor.schedule as schedule

    # call k takes durations[k] seconds: a cold first call of 2 s, then ~0.1 s
    durations = [2.0, 0.09, 0.12, 0.1]
    ends = np.cumsum(durations)
    starts = np.concatenate([[0.0], ends[:-1]])
    clock = iter(np.stack([starts, ends], 1).ravel().tolist())  # start, end of each call
    monkeypatch.setattr(schedule.time, "perf_counter", lambda: next(clock))
    lat = LatencyModel(LatencyConfig(seconds="auto", warmup_calls=3), 0.02)
    with pytest.raises(ValueError, match="calibrate"):
        _ = lat.planned_steps
    assert lat.calibrate(lambda: None) == pytest.approx(0.1)
    assert lat.planned_steps == 5


def test_executor_latency_from_config_and_from_timing_a_policy(desc, arms_model, monkeypatch):
    import stack.executor.schedule as schedule

    ex = Executor(
        ExecutorConfig(latency=LatencyConfig(seconds=0.3)), desc, arms_model, chunk_rows=17
    )
    assert ex.latency_s() == pytest.approx(0.3)

    now = [0.0]  # the policy's calls advance this clock: 2 s cold, then 0.08-0.12 s
    monkeypatch.setattr(schedule.time, "perf_counter", lambda: now[0])

    class SlowPolicy:
        image_size = 32
        cameras = ("cam_high", "cam_left_wrist", "cam_right_wrist")
        calls = 0

        def infer(self, obs, z_mod=1, seed=0, guide=None):
            assert obs["images"]["cam_high"].shape == (32, 32, 3)
            now[0] += (2.0, 0.12, 0.08, 0.1)[SlowPolicy.calls]
            SlowPolicy.calls += 1
            return {"actions": np.zeros((17, 14), np.float32)}

    ex = Executor(
        ExecutorConfig(latency=LatencyConfig(seconds="auto")), desc, arms_model, chunk_rows=17
    )
    assert ex.latency_s(SlowPolicy()) == pytest.approx(0.1) and SlowPolicy.calls == 4
    assert ex.latency_s() == pytest.approx(0.1)  # calibrated once, then kept
