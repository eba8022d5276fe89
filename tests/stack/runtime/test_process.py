"""summary.json's `process` sample: what the process holds at an episode's end."""

import sys
import threading

import pytest

from stack.runtime import process

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


@linux
def test_the_sample_sees_a_file_and_a_thread_more(tmp_path):
    before = process.sample()
    assert before["rss_mb"] > 0 and before["threads"] >= 1
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    with open(tmp_path / "f", "w"):
        worker.start()
        during = process.sample()
        stop.set()
        worker.join()
    # >=: other tests' threads (zenoh, rerun) may come and go in this process meanwhile
    assert during["open_files"] >= before["open_files"] + 1
    assert during["threads"] >= before["threads"] + 1
    assert during["python_threads"] >= before["python_threads"] + 1


@linux
def test_freed_heap_memory_goes_back_to_the_os():
    """Many small blocks freed stay in glibc's heap (resident); the trim returns them."""
    blocks = [bytearray(2000) for _ in range(60_000)]  # ~120 MB in blocks malloc keeps
    for b in blocks:
        b[0] = 1  # touched: resident
    keep = blocks[-1]  # the heap's top stays in use, so only a trim can give it back
    del blocks
    held = process.sample()["rss_mb"]
    assert process.release_freed_memory()
    after = process.sample()["rss_mb"]
    assert keep[0] == 1 and after < held - 50


def test_an_episode_held_in_a_cycle_is_freed_at_its_end():
    """An episode's objects refer to one another (callbacks, closures over their owners):
    without a full collection their native memory waits for Python's collector, episodes
    later. The episode's end frees them."""
    import gc
    import weakref

    import numpy as np

    class Part:
        def __init__(self) -> None:
            self.frames = np.ones((1000, 1000))  # 8 MB held by the cycle
            self.callback = lambda: self  # the cycle: the part's own closure

    gc.disable()  # no automatic pass in between: only the episode's end may free it
    try:
        part = Part()
        gone = weakref.ref(part)
        del part
        assert gone() is not None  # a cycle: reference counting alone does not free it
        process.release_freed_memory()
        assert gone() is None
    finally:
        gc.enable()


@linux
def test_the_heap_keeps_two_arenas_unless_the_environment_says(monkeypatch):
    """glibc keeps each busy thread's freed pages in that thread's arena: the stack asks for
    two at its start (a realtime soak stays level); a MALLOC_ARENA_MAX given wins."""
    monkeypatch.delenv("MALLOC_ARENA_MAX", raising=False)
    assert process.limit_heap_arenas()
    monkeypatch.setenv("MALLOC_ARENA_MAX", "4")
    assert not process.limit_heap_arenas()
