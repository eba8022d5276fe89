"""The policy channel: a request's life, and an outage reported once per outage."""

import threading

import numpy as np

from robots.aloha.interface import CameraFrame, Observation
from stack.errors import PolicyUnavailable
from stack.runtime.channel import PolicyChannel
from stack.runtime.loop_safety import SafetyVerdict

CAMS = ("cam_high",)


class Policy:
    """Answers every request but the ones it is told to fail (a server that went away)."""

    name, horizon, action_dim, state_dim = "p", 5, 14, 14
    cameras, image_size, uses_depth, supports_guidance = CAMS, 8, False, False
    num_action_tokens = capacity_ratio = None

    def __init__(self, failing: set[int]) -> None:
        self.failing, self.calls = failing, 0

    def infer(self, obs, z_mod=1, seed=0, guide=None):
        self.calls += 1
        if self.calls in self.failing:
            raise PolicyUnavailable(f"call {self.calls}: no server")
        return {"actions": np.zeros((self.horizon, 14), np.float32), "routing": []}


class Executor:  # the channel's side of the executor: wants a chunk at every step
    def __init__(self) -> None:
        self.added, self.cancelled = [], 0

    def wants_chunk(self, step): return True
    def begin_request(self, step, delay): return None
    def cancel_request(self): self.cancelled += 1
    def add_chunk(self, actions, obs_step, usable_step):
        self.added.append(obs_step)
        return True


class Safety:  # accepts every chunk
    def accept_chunk(self, chunk, t): return True, []
    def chunk_started(self): pass


def obs(t):
    frame = CameraFrame(np.zeros((16, 16, 3), np.uint8), t)
    return Observation(t, np.zeros(14), np.zeros(14), {"cam_high": frame})


def run(policy, steps, delay_s=0.0, beside=False):
    ex = Executor()
    ch = PolicyChannel(policy, ex, Safety(), prompt="p", episode_seed=1, control_dt=0.02,
                       delay_s=delay_s, realtime=False, beside=beside)
    kinds, chunks = [], []
    for step in range(steps):
        t = step * 0.02
        x = ch.receive(step, t)
        events = ch.ask(x, step, t, obs(t), 0, SafetyVerdict(z_mod=0))
        kinds += [(step, e.kind) for e in [*x.events, *events]]
        chunks.append(x.chunk is not None)
    ch.close()
    return kinds, chunks, ex


def test_an_outage_is_reported_once_and_a_second_one_again():
    kinds, chunks, ex = run(Policy(failing={2, 3, 6}), steps=8)
    # calls 2-3 (steps 1-2) are one outage, call 6 (step 5) a second one after an answer
    assert kinds == [(1, "policy_unavailable"), (5, "policy_unavailable")]
    assert chunks == [True, False, False, True, True, False, True, True]
    assert ex.cancelled == 3  # every failed request is forgotten, so the next step asks


def test_a_delayed_chunk_arrives_when_its_time_has_come():
    kinds, chunks, ex = run(Policy(failing=set()), steps=7, delay_s=0.05)  # 3 steps
    assert kinds == [] and chunks == [False, False, False, True, False, False, True]
    assert ex.added == [0, 3]  # one request in flight at a time


class SeedEcho(Policy):
    """Answers with its call seed in every cell, and notes the thread it ran on."""

    def __init__(self) -> None:
        super().__init__(failing=set())
        self.threads: set[str] = set()

    def infer(self, obs, z_mod=1, seed=0, guide=None):
        self.threads.add(threading.current_thread().name)
        out = super().infer(obs, z_mod, seed, guide)
        out["actions"][:] = seed
        return out


def test_a_policy_computing_beside_the_loop_gives_the_same_chunks_at_the_same_steps():
    alone, beside = SeedEcho(), SeedEcho()
    kinds_a, chunks_a, ex_a = run(alone, steps=12, delay_s=0.05)
    kinds_b, chunks_b, ex_b = run(beside, steps=12, delay_s=0.05, beside=True)
    assert (kinds_a, chunks_a, ex_a.added) == (kinds_b, chunks_b, ex_b.added)
    assert ex_b.added == [0, 3, 6]  # the 4th was in flight at the end (closing drops it)
    assert alone.threads == {threading.current_thread().name}
    assert len(beside.threads) == 1 and beside.threads != alone.threads


def test_without_a_delay_a_chunk_is_computed_on_the_loop_thread_as_it_is_used_at_once():
    p = SeedEcho()
    _, chunks, _ = run(p, steps=3, delay_s=0.0, beside=True)
    assert chunks == [True, True, True] and p.threads == {threading.current_thread().name}


def test_with_frames_drawn_beside_the_loop_a_request_waits_for_drawn_frames():
    """await_drawn (the twin draws on its camera thread): frames still to be drawn hold a
    request back, the loop's thread never draws them, until MAX_FRAME_WAIT_STEPS."""
    from stack.runtime.channel import MAX_FRAME_WAIT_STEPS

    policy, ex = Policy(set()), Executor()
    ex.holding = False
    ch = PolicyChannel(policy, ex, Safety(), prompt="p", episode_seed=1, control_dt=0.02,
                       delay_s=0.0, realtime=False)
    ch.await_drawn = True
    drawn = []

    def undrawn(t):
        frame = CameraFrame(lambda: drawn.append(t) or np.zeros((16, 16, 3), np.uint8), t)
        return Observation(t, np.zeros(14), np.zeros(14), {"cam_high": frame})

    waited = [ch.may_ask(k, undrawn(k * 0.02)) for k in range(MAX_FRAME_WAIT_STEPS)]
    assert not any(waited) and drawn == []
    assert ch.may_ask(MAX_FRAME_WAIT_STEPS, undrawn(0.5))  # waited long enough: once
    assert ch.may_ask(MAX_FRAME_WAIT_STEPS + 1, obs(0.52))  # drawn: at once
    assert ch.wants_within(30, 1)
    ex.holding = True  # a hold waits for the frames the monitors have drawn, however long
    assert not any(ch.may_ask(40 + k, undrawn(0.8)) for k in range(2 * MAX_FRAME_WAIT_STEPS))
    assert ch.may_ask(100, obs(2.0)) and not ch.wants_within(100, 1)
    ex.holding = False
    ch.await_drawn = False
    assert ch.may_ask(31, undrawn(0.62))  # simulated time: the reader draws
