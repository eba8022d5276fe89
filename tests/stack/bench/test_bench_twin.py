"""`stack bench twin`'s overlap figure: physics and drawing one after the other and at once."""

import threading

from stack.bench.twin import _overlap_figures


def test_the_overlap_figure_times_both_ways_and_leaves_no_thread_behind():
    before = threading.active_count()
    o = _overlap_figures(periods=1)
    assert set(o) == {"physics_ms", "render_ms", "serial_ms", "parallel_ms", "speedup"}
    assert o["physics_ms"] > 0 and o["render_ms"] > 0
    assert o["serial_ms"] >= max(o["physics_ms"], o["render_ms"]) - 0.01  # rounded figures
    assert abs(o["speedup"] - o["serial_ms"] / o["parallel_ms"]) < 0.05
    assert threading.active_count() == before
