"""The loop's clock: deadlines on the wall clock, nothing kept on simulated time."""

import pytest

from stack.runtime import pacing
from stack.runtime.episode import Ending
from stack.runtime.loop_safety import SafetyVerdict
from stack.runtime.pacing import LoopClock

DT = 0.02


class FakeTime:
    """The wall clock, moved by the test (work) and by the loop's own sleep."""

    def __init__(self) -> None:
        self.now = 100.0

    def monotonic(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.now += s


class Twin:
    def __init__(self) -> None:
        self.advanced = 0.0

    def advance(self, dt: float) -> None:
        self.advanced += dt


@pytest.fixture
def clock(monkeypatch):
    fake = FakeTime()
    monkeypatch.setattr(pacing.time, "monotonic", fake.monotonic)
    monkeypatch.setattr(pacing.time, "sleep", fake.sleep)
    return fake


def run(loop: LoopClock, fake: FakeTime, work_s: list[float]) -> list[float | None]:
    late = []
    for w in work_s:
        late.append(loop.start())
        fake.now += w
        loop.end()
    return late


def test_simulated_time_keeps_no_wall_clock(clock):
    twin = Twin()
    loop = LoopClock(DT, twin, realtime=False)
    assert run(loop, clock, [0.05, 0.05]) == [None, None]
    assert twin.advanced == pytest.approx(2 * DT) and clock.now == pytest.approx(100.1)
    assert loop.summary() == {"clock": "sim"}


def test_a_loop_that_keeps_its_period_misses_nothing(clock):
    loop = LoopClock(DT, Twin(), realtime=True)
    late = run(loop, clock, [0.005, 0.019, 0.0])
    assert late == [0.0, 0.0, 0.0] and clock.now == pytest.approx(100.0 + 3 * DT)
    s = loop.summary()
    assert s["clock"] == "wall" and s["missed_deadlines"] == 0 and s["jitter_ms_max"] == 0.0


def test_an_overrun_misses_one_deadline_and_the_schedule_starts_again(clock):
    loop = LoopClock(DT, None, realtime=False)  # no twin: the real robot, always wall clock
    late = run(loop, clock, [0.055, 0.005, 0.005, 0.03, 0.005, 0.005])
    assert late[1] == pytest.approx(0.035)  # began a whole period late or more: missed
    assert late[2] == pytest.approx(0.0)  # no burst of steps to catch up: on time again
    assert late[4] == pytest.approx(0.01)  # late, but within its period: jitter, not a miss
    assert late[5] == pytest.approx(0.0)
    s = loop.summary()
    assert s["missed_deadlines"] == 1 and s["steps"] == 6
    assert s["jitter_ms_max"] == pytest.approx(35.0)


def test_too_many_missed_deadlines_end_the_episode():
    calm = SafetyVerdict(z_mod=1)
    assert not Ending(settle_steps=5, max_missed=None).reached(calm, None, missed=10**6)
    end = Ending(settle_steps=5, max_missed=3)
    assert not end.reached(calm, None, missed=3)
    assert end.reached(calm, None, missed=4)
    assert end.reason.startswith("aborted: the loop missed 4 control deadlines")
