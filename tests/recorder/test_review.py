"""`stack review`: bad paths are one clear error; --web serves the viewer and the file."""

from __future__ import annotations

import socket
import urllib.request

import pytest

from stack.errors import UserError
from stack.recorder import Recorder, WriterSettings
from stack.recorder.web_viewer import ANALYTICS_OFF, ViewerFront, _byte_range
from stack.review import check_recording, review, serve_web, stop
from tests.recorder import episode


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
