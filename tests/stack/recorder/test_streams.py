"""Recording episode after episode in one process leaves no threads behind, and every
file still carries its blueprint (stack/recorder/streams.py)."""

from __future__ import annotations

import os

from stack.recorder import Recorder, WriterSettings
from stack.recorder.readback import Recording
from tests.stack.recorder import episode


def _threads() -> int:
    return len(os.listdir("/proc/self/task"))


def test_six_recordings_in_a_row_keep_the_thread_count(tmp_path):
    recs = list(episode.records(10))
    counts = []
    for i in range(6):
        rec = Recorder(tmp_path / f"e{i}.rrd", WriterSettings(max_frames=len(recs)))
        rec.start(episode.meta())
        for r in recs:
            rec.on_step(r)
        rec.finish({"steps": len(recs)})
        assert rec.status["error"] is None
        counts.append(_threads())
    assert counts[-1] <= counts[0], counts  # was +4 per recording (rerun-io/rerun#2116)
    for i in (0, 5):
        back = Recording(tmp_path / f"e{i}.rrd")
        assert len(back.blueprints) == 1


def test_eval_rrd_rewritten_after_every_episode_keeps_the_thread_count(tmp_path):
    from stack.eval.rrd import write_rrd

    row = {"seed": 1, "score": 100.0, "success": True, "subgoals": {"fold": True},
           "end_reason": "success"}
    report = {"policy": "p", "depth": "on", "faults": [], "episodes": 1, "errors": 0,
              "success_rate": 1.0, "ci95": [0.2, 1.0], "mean_score": 100.0,
              "score_ci95": [100.0, 100.0], "per_episode": [row]}
    counts = []
    for _ in range(5):
        write_rrd([report], tmp_path / "eval.rrd")
        counts.append(_threads())
    assert counts[-1] <= counts[0], counts
