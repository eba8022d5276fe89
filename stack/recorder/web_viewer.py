"""The Rerun web viewer for one recording, on 127.0.0.1 only, with its analytics off.

Rerun's web viewer keeps its analytics setting in the browser (localStorage
`rerun_config`), out of reach of the server's own settings. So the viewer is served
through a small same-origin front: it relays Rerun's viewer files, turns analytics off
in the page before the viewer starts, allows the page to connect to its own origin only
(a Content-Security-Policy: telemetry and update checks are refused by the browser), and
serves the .rrd itself (same origin: no CORS, no gRPC server; read over HTTP).
"""

from __future__ import annotations

import http.client
import shutil
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import quote

HOST = "127.0.0.1"
RECORDING_PATH = "/recording/"
# Runs before the viewer's wasm: keep (or create) the browser's Rerun config, analytics off.
ANALYTICS_OFF = (
    "<script>try{var k='rerun_config',c=JSON.parse(localStorage.getItem(k)||'{}');"
    "if(!c.analytics_id){c.analytics_id=(crypto.randomUUID?crypto.randomUUID():"
    "String(Math.random()).slice(2)).replace(/-/g,'')}"
    "if(!c.metadata){c.metadata={}}c.analytics_enabled=false;"
    "localStorage.setItem(k,JSON.stringify(c))}catch(e){}</script>"
)
HOP_BY_HOP = {"connection", "keep-alive", "transfer-encoding", "content-length", "server", "date"}


class ViewerFront:
    """Serves `rrd` and the viewer (relayed from Rerun's server on `viewer_port`) on `port`."""

    def __init__(self, rrd: Path, port: int, viewer_port: int) -> None:
        self.rrd = rrd
        self.viewer_port = viewer_port
        self.server = ThreadingHTTPServer((HOST, port), _handler(self))
        self.server.daemon_threads = True
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    @property
    def port(self) -> int:
        return self.server.server_address[1]

    @property
    def recording_url(self) -> str:
        return f"http://{HOST}:{self.port}{RECORDING_PATH}{quote(self.rrd.name)}"

    @property
    def url(self) -> str:
        return (f"http://{HOST}:{self.port}/?url={quote(self.recording_url, safe='')}"
                "&hide_welcome_screen")

    def start(self) -> None:
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


class _Handler(BaseHTTPRequestHandler):
    """The recording (byte ranges) from this server; everything else relayed to the
    viewer's own server, its page with the recording's URL injected."""

    front: ViewerFront  # set on the class that `_handler` makes for one viewer

    def log_message(self, format: str, *args: object) -> None:  # quiet: no access log
        pass

    def do_GET(self) -> None:
        if self.path.split("?")[0].startswith(RECORDING_PATH):
            self._recording(body=True)
        else:
            self._relay()

    def do_HEAD(self) -> None:
        if self.path.split("?")[0].startswith(RECORDING_PATH):
            self._recording(body=False)
        else:
            self.send_error(405)

    def _recording(self, body: bool) -> None:
        """The .rrd, whole or a byte range (the viewer reads the footer's index first)."""
        size = self.front.rrd.stat().st_size
        span = _byte_range(self.headers.get("Range"), size)
        if span is None:
            self.send_response(416)
            self.send_header("Content-Range", f"bytes */{size}")
            self.end_headers()
            return
        start, end = span
        partial = (start, end) != (0, size - 1)
        self.send_response(206 if partial else 200)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Content-Length", str(end - start + 1))
        if partial:
            self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        if not body:
            return
        with self.front.rrd.open("rb") as f:
            f.seek(start)
            left = end - start + 1
            while left > 0:
                block = f.read(min(left, 1 << 20))
                if not block:
                    break
                self.wfile.write(block)
                left -= len(block)

    def _relay(self) -> None:
        page = self.path.split("?")[0] in ("/", "/index.html")
        conn = http.client.HTTPConnection(HOST, self.front.viewer_port, timeout=30)
        headers = {"Accept-Encoding": "identity" if page else
                   self.headers.get("Accept-Encoding", "identity")}
        try:
            conn.request("GET", self.path, headers=headers)
            resp = conn.getresponse()
            body = resp.read() if page else None
            if page and body is not None:
                body = _inject(body)
            self.send_response(resp.status)
            if page:  # the browser may fetch from this origin only: no telemetry, no calls out
                self.send_header("Content-Security-Policy", "connect-src 'self'")
            for key, value in resp.getheaders():
                if key.lower() not in HOP_BY_HOP:
                    self.send_header(key, value)
            length = len(body) if body is not None else resp.getheader("Content-Length")
            if length is not None:
                self.send_header("Content-Length", str(length))
            self.end_headers()
            if body is not None:
                self.wfile.write(body)
            else:
                shutil.copyfileobj(resp, self.wfile, 1 << 20)
        except OSError:
            self.send_error(502, "the Rerun viewer server did not answer")
        finally:
            conn.close()


def _handler(front: ViewerFront) -> type[BaseHTTPRequestHandler]:
    return type("Handler", (_Handler,), {"front": front})

def _byte_range(header: str | None, size: int) -> tuple[int, int] | None:
    """(first, last) byte of a `Range: bytes=...` request (one range), None if unsatisfiable."""
    whole = (0, size - 1)
    if not header or not header.startswith("bytes=") or "," in header:
        return whole
    first, _, last = header[len("bytes="):].strip().partition("-")
    try:
        if first == "":  # the last N bytes
            n = int(last)
            return (max(0, size - n), size - 1) if n > 0 else None
        a = int(first)
        b = min(int(last), size - 1) if last else size - 1
    except ValueError:
        return whole
    return (a, b) if 0 <= a <= b else None


def _inject(page: bytes) -> bytes:
    tag = b"<head>"
    at = page.find(tag)
    at = at + len(tag) if at >= 0 else 0
    return page[:at] + ANALYTICS_OFF.encode() + page[at:]
