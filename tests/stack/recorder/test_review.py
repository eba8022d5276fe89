"""`stack review`: bad paths are one clear error; --web serves the viewer and the file."""

from __future__ import annotations

import socket
import urllib.request
from pathlib import Path

import pytest

from stack.cli import main
from stack.commands.review import check_recording, review, serve_web, stop
from stack.errors import UserError
from stack.recorder import Recorder, WriterSettings
from stack.recorder.repair import FILE_HEADER, MESSAGE_HEADER
from stack.recorder.web_viewer import ANALYTICS_OFF, ViewerFront, _byte_range
from tests.stack.recorder import episode


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    path = tmp_path_factory.mktemp("review") / "episode.rrd"
    rec = Recorder(path, WriterSettings(max_frames=8))
    rec.start(episode.meta())
    for r in episode.records(5):
        rec.on_step(r)
    rec.finish({})
    return path


def test_missing_folder_and_foreign_files_are_one_clear_error(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        review(str(tmp_path / "nope.rrd"))
    with pytest.raises(UserError, match="is a folder"):
        check_recording(str(tmp_path))
    fake = tmp_path / "notes.rrd"
    fake.write_text("not a recording")
    with pytest.raises(UserError, match="not a Rerun recording"):
        check_recording(str(fake))


def messages(path: Path) -> list[tuple[int, int, int]]:
    """(offset, kind, length) of each message up to and with the End message."""
    data, out, at = path.read_bytes(), [], FILE_HEADER
    while True:
        kind, length = MESSAGE_HEADER.unpack_from(data, at)
        out.append((at, kind, length))
        if kind == 0:
            return out
        at += MESSAGE_HEADER.size + length


@pytest.mark.parametrize("keep", [4, 1000])
def test_a_truncated_recording_is_refused_before_serving(capsys, tmp_path, rrd, keep):
    cut = tmp_path / "trunc.rrd"
    cut.write_bytes(rrd.read_bytes()[:keep])
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    # Refused in check_recording, before a viewer or the front is started.
    assert main(["review", str(cut), "--web", "--port", str(port)]) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"recording {cut} is truncated or corrupt" in err and "re-record it" in err, err
    assert "serving" not in out


def test_a_corrupt_payload_is_refused(tmp_path, rrd):
    data = bytearray(rrd.read_bytes())
    # Zeros over the head of the largest message's payload: its framing stays intact.
    at, _, _ = max(messages(rrd)[:-1], key=lambda m: m[2])
    start = at + MESSAGE_HEADER.size
    data[start:start + 64] = bytes(64)
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(data)
    with pytest.raises(UserError, match="is truncated or corrupt"):
        check_recording(str(bad))


def test_a_killed_runs_torn_tail_is_reviewed_with_a_note(capsys, tmp_path, rrd):
    # A SIGKILL leaves no footer and maybe a torn last message; what came before is kept.
    end = messages(rrd)[-1][0]
    torn = tmp_path / "killed.rrd"
    torn.write_bytes(rrd.read_bytes()[:end - 5])
    assert check_recording(str(torn)) == torn
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "was cut short" in err, err


def test_a_taken_port_is_one_clear_error(rrd):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        with pytest.raises(UserError, match="in use"):
            serve_web(rrd, s.getsockname()[1])


def test_web_review_serves_the_viewer_and_the_recording_on_loopback(rrd):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc, front = serve_web(rrd, port)
    try:
        assert front.url.startswith(f"http://127.0.0.1:{port}/?url=")
        page = urllib.request.urlopen(front.url, timeout=30)
        html = page.read().decode()
        assert ANALYTICS_OFF in html and "re_viewer" in html
        assert page.headers["Content-Security-Policy"] == "connect-src 'self'"
        data = urllib.request.urlopen(front.recording_url, timeout=30).read()
        assert data == rrd.read_bytes()
        tail = urllib.request.Request(front.recording_url, headers={"Range": "bytes=-100"})
        part = urllib.request.urlopen(tail, timeout=30)
        assert part.status == 206 and part.read() == data[-100:]
    finally:
        stop(proc)
        front.close()
    assert proc.poll() is not None


def test_byte_ranges():
    assert _byte_range(None, 10) == (0, 9)
    assert _byte_range("bytes=2-4", 10) == (2, 4)
    assert _byte_range("bytes=7-", 10) == (7, 9)
    assert _byte_range("bytes=-3", 10) == (7, 9)
    assert _byte_range("bytes=12-", 10) is None


def test_the_front_binds_loopback_only(rrd):
    front = ViewerFront(rrd, 0, viewer_port=1)
    try:
        assert front.server.server_address[0] == "127.0.0.1"
    finally:
        front.server.server_close()
