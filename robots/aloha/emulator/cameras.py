"""The emulated robot's cameras as HTTP MJPEG streams on loopback, one per camera, which the
driver's OpenCV VideoCapture opens as it would an IP camera (a V4L2 device on the robot).

Frames come from the emulator's loop (the twin's renderer); each client gets the newest
frame as a multipart JPEG part; a client that falls behind skips frames, never queues them.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Protocol

import cv2
import numpy as np

BOUNDARY = b"frame"

# publish(camera, rgb uint8[H,W,3] | None, depth float32[H,W] metres | None, stamp)
Publish = Callable[[str, np.ndarray | None, np.ndarray | None, float], None]


class Cameras(Protocol):
    """What draws the emulated cameras. The physics loop asks for a frame (`capture`, on
    its own thread: it must return at once); the frames go to `publish`, from whichever
    thread draws them."""

    names: tuple[str, ...]
    depth: bool  # whether frames carry depth (served as depth cameras)

    def start(self, publish: Publish) -> None: ...

    def capture(self, stamp: float, cameras: tuple[str, ...]) -> None: ...

    def stop(self) -> None: ...

    @property
    def stats(self) -> dict[str, int | str]:
        """What was drawn, e.g. {drawn, skipped}: for the emulator's status."""


class PictureCameras:
    """Cameras whose frames a function makes on the physics thread (tests; RGB, and depth
    where `pictures` gives it: {camera: rgb} or {camera: (rgb, depth metres)})."""

    def __init__(self, pictures: Callable[[], dict], names: tuple[str, ...], depth=False):
        self.pictures, self.names, self.depth = pictures, tuple(names), bool(depth)
        self._publish: Publish | None = None

    def start(self, publish: Publish) -> None:
        self._publish = publish

    def capture(self, stamp: float, cameras: tuple[str, ...]) -> None:
        for name, frame in self.pictures().items():
            if name in cameras and self._publish is not None:
                rgb, depth = frame if isinstance(frame, tuple) else (frame, None)
                self._publish(name, rgb, depth, stamp)

    def stop(self) -> None:
        self._publish = None

    @property
    def stats(self) -> dict[str, int | str]:
        return {}


class MjpegServer:
    def __init__(self, cameras: tuple[str, ...], quality: int = 85):
        self.cameras, self.quality = tuple(cameras), quality
        self._jpeg: dict[str, tuple[int, bytes]] = {}  # name -> (sequence number, JPEG)
        self._changed = threading.Condition()
        self._server: ThreadingHTTPServer | None = None
        self._clients = dict.fromkeys(self.cameras, 0)
        self.stopped = threading.Event()

    def start(self) -> None:
        server = ThreadingHTTPServer(("127.0.0.1", 0), _handler(self))
        server.daemon_threads = True
        threading.Thread(target=server.serve_forever, name="mjpeg", daemon=True).start()
        self._server = server

    def stop(self) -> None:
        self.stopped.set()
        with self._changed:
            self._changed.notify_all()
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()

    def url(self, name: str) -> str:
        return f"http://127.0.0.1:{self._server.server_address[1]}/{name}.mjpg"

    def watched(self, name: str) -> bool:
        """Whether a client has this camera's stream open."""
        return self._clients.get(name, 0) > 0

    def publish(self, name: str, rgb: np.ndarray) -> None:
        ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_JPEG_QUALITY, self.quality])
        if not ok:
            return
        with self._changed:
            seq = self._jpeg.get(name, (0, b""))[0] + 1
            self._jpeg[name] = (seq, jpg.tobytes())
            self._changed.notify_all()

    def next_frame(self, name: str, after: int) -> tuple[int, bytes] | None:
        """The newest frame newer than `after` (waits up to 1 s), None when stopping."""
        with self._changed:
            self._changed.wait_for(lambda: self.stopped.is_set()
                                   or self._jpeg.get(name, (0, b""))[0] > after, timeout=1.0)
            if self.stopped.is_set():
                return None
            return self._jpeg.get(name, (after, b""))


def _handler(server: MjpegServer):
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # quiet: the emulator prints its own events
            pass

        def do_GET(self) -> None:  # noqa: N802 (http.server's name)
            name = self.path.strip("/").removesuffix(".mjpg")
            if name not in server.cameras:
                self.send_error(404, f"no camera {name}")
                return
            self.send_response(200)
            kind = f"multipart/x-mixed-replace; boundary={BOUNDARY.decode()}"
            self.send_header("Content-Type", kind)
            self.end_headers()
            server._clients[name] += 1
            try:
                self._stream(name)
            finally:
                server._clients[name] -= 1

        def _stream(self, name: str) -> None:
            seq = 0
            while (got := server.next_frame(name, seq)) is not None:
                seq, jpg = got
                if not jpg:
                    continue
                head = b"--%s\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % (
                    BOUNDARY, len(jpg))
                try:
                    self.wfile.write(head + jpg + b"\r\n")
                except (BrokenPipeError, ConnectionResetError):
                    return

    return Handler
