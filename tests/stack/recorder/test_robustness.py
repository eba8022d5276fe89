"""Recording never stalls or breaks the episode: pressure, bad paths, kills, failed writes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from stack.errors import UserError
from stack.recorder import Recorder, WriterSettings
from stack.recorder import entities as E
from stack.recorder.readback import Recording
from tests.stack.recorder import episode

REPO = Path(__file__).resolve().parents[3]


def _child(path: Path, mode: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "tests.stack.recorder.child", str(path), mode],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def test_under_pressure_steps_are_kept_light_or_dropped_and_counted(tmp_path):
    path = tmp_path / "episode.rrd"
    rec = Recorder(path, WriterSettings(max_frames=2, max_light=3))
    rec.start(episode.meta())
    recs = list(episode.records(30))
    for r in recs:  # all at once: far faster than the writer
        rec.on_step(r)
    rec.finish({})
    st = rec.status
    assert st["seen"] == 30 and st["light"] > 0 and st["dropped"] > 0
    assert st["written"] + st["dropped"] == 30
    back = Recording(path)
    assert len(back.steps(E.joints("command"), "Scalars:scalars")) == st["written"]
    assert len(back.column(E.cam_rgb("cam_high"), "EncodedImage:blob")) < st["written"]
    notes = [t[0] for t in back.column(E.SAFETY_EVENTS, "TextLog:text")]
    assert any(n.startswith("recorder_pressure:") and f"{st['dropped']} dropped" in n
               for n in notes)


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("episode.txt", "must end in .rrd"),
        ("missing/episode.rrd", "does not exist"),
    ],
)
def test_a_bad_path_is_one_clear_error_at_start(tmp_path, name, message):
    with pytest.raises(UserError, match=message):
        Recorder(tmp_path / name).start(episode.meta())


def test_an_unwritable_place_is_one_clear_error_at_start():
    # /proc refuses new files even to root, where permission bits would not
    with pytest.raises(UserError, match="cannot write the recording|no permission"):
        Recorder("/proc/self/episode.rrd").start(episode.meta())


def test_a_killed_episode_leaves_a_readable_file_up_to_the_last_flush(tmp_path):
    path = tmp_path / "episode.rrd"
    child = _child(path, "kill")
    try:
        line = child.stdout.readline()
        assert line.startswith("flushed "), child.stderr.read()[-2000:]
        flushed = int(line.split()[1])
        child.send_signal(signal.SIGKILL)
        child.wait(10)
    finally:
        if child.poll() is None:
            child.kill()
    back = Recording(path)  # no footer, maybe a torn last message
    steps = back.steps(E.joints("command"), "Scalars:scalars")
    assert len(steps) >= flushed and steps == list(range(len(steps)))
    assert len(back.blueprints) == 1
    assert E.cam_rgb("cam_high") in back.entity_paths()


def test_a_failed_write_mid_episode_stops_the_recorder_not_the_episode(tmp_path):
    path = tmp_path / "episode.rrd"
    child = _child(path, f"fsize={3_000_000}")  # the OS refuses writes past 3 MB
    out, err = child.communicate(timeout=120)
    assert child.returncode == 0, err[-2000:]
    status = json.loads(out.strip().splitlines()[-1])
    assert status["steps"] == 150  # the episode ran to its end
    assert status["problems"] == ["recorder_stopped"]
    assert "file size limit" in status["error"]
    assert status["written"] + status["dropped"] == 150 and status["dropped"] > 0
    assert "recorder stopped writing" in err  # one clear line for the user
    back = Recording(path)
    assert len(back.steps(E.joints("command"), "Scalars:scalars")) >= status["flushed"]
    assert os.path.getsize(path) <= 3_000_000
