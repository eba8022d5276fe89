"""A camera through OpenCV's VideoCapture, on its own thread: the newest frame and its stamp.

A source is a V4L2 device index or path (ALOHA's cameras: MJPG at 640 x 480, 30 frames/s)
or any URL or file OpenCV opens. A read never blocks the control loop: it returns the
newest frame the thread grabbed, stamped with `time.monotonic()` at grab; a camera that
stops delivering keeps its last stamp (the stack's staleness monitor sees it age) while the
thread reopens the source.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol

import cv2

from robots.aloha.driver import CameraReading


class Camera(Protocol):
    """A camera the driver reads: on its own thread; `read()` returns at once, the newest
    frame (colour, depth or both) with its grab stamp, or None before the first."""

    last_error: str

    def start(self) -> None: ...

    def stop(self, wait_s: float = 1.0) -> None: ...

    def read(self) -> CameraReading | None: ...

class CameraThread:
    """What every driver camera shares: one reader thread that keeps the newest reading
    under a lock, started and stopped in bounded time (a thread still inside FFmpeg or a
    vendor SDK when the interpreter exits aborts the process). Subclasses grab in `_run`
    and hand each reading to `_publish`."""

    def __init__(self, thread_name: str) -> None:
        self.frames = 0
        self.failures = 0
        self.last_error = ""
        self._thread_name = thread_name
        self._reading: CameraReading | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name=self._thread_name, daemon=True)
        self._thread.start()

    def stop(self, wait_s: float = 1.0) -> None:
        """Ends the thread (a read in flight ends at the next frame or its timeout)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=wait_s)

    def read(self) -> CameraReading | None:
        """The newest reading, at once (the `Camera` face)."""
        with self._lock:
            return self._reading

    def _publish(self, reading: CameraReading) -> None:
        with self._lock:
            self._reading = reading
        self.frames += 1

    def _run(self) -> None:
        raise NotImplementedError


class OpenCVCamera(CameraThread):
    def __init__(self, source: str | int, width: int = 640, height: int = 480,
                 fps: float = 30.0, size: tuple[int, int] | None = None,
                 reopen_s: float = 0.5):
        self.source = int(source) if str(source).isdigit() else source
        super().__init__(f"camera-{self.source}")
        self.width, self.height, self.fps = width, height, fps
        self.size = tuple(size) if size else None  # (width, height) the stack wants
        self.reopen_s = reopen_s

    def _open(self) -> cv2.VideoCapture:
        # bounded opens and reads: a source that goes quiet must not hold this thread (a
        # capture thread inside FFmpeg at interpreter exit aborts the process)
        timeouts = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, 2000, cv2.CAP_PROP_READ_TIMEOUT_MSEC, 500]
        cap = cv2.VideoCapture(self.source, cv2.CAP_ANY, timeouts)
        if isinstance(self.source, int) or str(self.source).startswith("/dev/"):
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*"MJPG"))
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
            cap.set(cv2.CAP_PROP_FPS, self.fps)
        return cap

    def _run(self) -> None:
        while not self._stop.is_set():
            cap = self._open()
            while cap.isOpened() and not self._stop.is_set():
                ok, bgr = cap.read()
                stamp = time.monotonic()
                if not ok or bgr is None:
                    break
                rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
                if self.size and (rgb.shape[1], rgb.shape[0]) != self.size:
                    rgb = cv2.resize(rgb, self.size, interpolation=cv2.INTER_AREA)
                self._publish(CameraReading(rgb, stamp))
            cap.release()
            self.failures += 1
            self.last_error = f"{self.source}: no frame; reopening"
            self._stop.wait(self.reopen_s)
