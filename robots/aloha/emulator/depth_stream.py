"""The emulated robot's depth cameras: 16-bit depth in millimetres (0 = no reading), as a
RealSense D405 gives it, aligned to its colour camera (drawn from the same view, same size),
streamed on loopback TCP, one port per camera, as FFV1 video (gray16le) in a NUT container.

Why this transport: pyrealsense2 cannot be installed here, and the driver must read depth
through an interface that exists outside this project. FFV1 is FFmpeg's lossless
intra-only codec with a 16-bit grey format (every millimetre arrives as sent, every frame
decodes on its own), NUT is FFmpeg's streamable container (no index, no seeking), and the
driver opens the stream with PyAV (`av.open("tcp://...")`, drivers/depth_camera.py), a
dependency the stack already has. Each client gets its own stream from its own first frame;
a client that falls behind skips frames, it never queues them.
"""

from __future__ import annotations

import socket
import threading

import av
import numpy as np

CODEC, PIXELS, CONTAINER = "ffv1", "gray16le", "nut"


def to_millimetres(depth_m: np.ndarray) -> np.ndarray:
    """Metres (NaN, Inf, <= 0: no reading) -> uint16 millimetres, 0 where no reading."""
    d = np.nan_to_num(np.asarray(depth_m, np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(np.round(d * 1000.0), 0, 65535).astype(np.uint16)


class DepthServer:
    def __init__(self, cameras: tuple[str, ...], rate_hz: float):
        self.cameras, self.rate_hz = tuple(cameras), float(rate_hz)
        self._frames: dict[str, tuple[int, np.ndarray]] = {}  # name -> (sequence, mm)
        self._changed = threading.Condition()
        self._sockets: dict[str, socket.socket] = {}
        self._clients = dict.fromkeys(self.cameras, 0)
        self.stopped = threading.Event()

    def start(self) -> None:
        for name in self.cameras:
            sock = socket.create_server(("127.0.0.1", 0))
            sock.settimeout(0.5)
            self._sockets[name] = sock
            threading.Thread(target=self._accept, args=(name, sock), name=f"depth-{name}",
                             daemon=True).start()

    def stop(self) -> None:
        self.stopped.set()
        with self._changed:
            self._changed.notify_all()
        for sock in self._sockets.values():
            sock.close()

    def url(self, name: str) -> str:
        return f"tcp://127.0.0.1:{self._sockets[name].getsockname()[1]}"

    def watched(self, name: str) -> bool:
        return self._clients.get(name, 0) > 0

    def publish(self, name: str, depth_m: np.ndarray) -> None:
        mm = to_millimetres(depth_m)
        with self._changed:
            seq = self._frames.get(name, (0, mm))[0] + 1
            self._frames[name] = (seq, mm)
            self._changed.notify_all()

    def _next(self, name: str, after: int) -> tuple[int, np.ndarray] | None:
        with self._changed:
            self._changed.wait_for(lambda: self.stopped.is_set()
                                   or self._frames.get(name, (0, None))[0] > after, timeout=1.0)
            if self.stopped.is_set():
                return None
            return self._frames.get(name)

    def _accept(self, name: str, sock: socket.socket) -> None:
        while not self.stopped.is_set():
            try:
                conn, _ = sock.accept()
            except TimeoutError:
                continue
            except OSError:  # closed by stop()
                return
            threading.Thread(target=self._serve, args=(name, conn), daemon=True,
                             name=f"depth-{name}-client").start()

    def _serve(self, name: str, conn: socket.socket) -> None:
        self._clients[name] += 1
        try:
            with conn, conn.makefile("wb", buffering=0) as f:
                self._stream(name, f)
        except (OSError, av.error.FFmpegError):
            pass  # the client went away
        finally:
            self._clients[name] -= 1

    def _stream(self, name: str, f) -> None:
        seq, out, stream = 0, None, None
        try:
            while (got := self._next(name, seq)) is not None:
                seq, mm = got
                if out is None:  # the stream's size is the first frame's
                    out = av.open(f, "w", format=CONTAINER, options={"fflags": "flush_packets"},
                                  buffer_size=4096)
                    stream = out.add_stream(CODEC, rate=max(1, round(self.rate_hz)))
                    stream.height, stream.width = mm.shape
                    stream.pix_fmt = PIXELS
                    n = 0
                frame = av.VideoFrame.from_ndarray(mm, format=PIXELS)
                frame.pts = n
                n += 1
                for packet in stream.encode(frame):
                    out.mux(packet)
        finally:
            if out is not None:
                out.close()
