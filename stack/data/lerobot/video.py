"""Camera streams as MP4 through PyAV: frames in at a fixed rate, frames back out.

Frame i of a file has pts i in a 1/fps time base, so its timestamp is exactly i / fps:
an episode's frames are found by the `from_timestamp` its metadata records.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from fractions import Fraction
from pathlib import Path

import av
import numpy as np

from stack.errors import UserError

os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints its banner to stderr otherwise

# codec name -> (encoder, pixel format, options). `lossless` keeps every pixel (H.264 in
# RGB at qp 0: a training round trip gives the same frames); `h264` (4:2:0, plays in any
# browser) and `av1` (LeRobot's default) are lossy and much smaller. g=2: a keyframe
# every other frame, as LeRobot writes, so a random frame decodes fast.
CODECS: dict[str, tuple[str, str, dict[str, str]]] = {
    "lossless": ("libx264rgb", "rgb24", {"crf": "0", "preset": "medium", "g": "2"}),
    "h264": ("libx264", "yuv420p", {"crf": "18", "preset": "medium", "g": "2"}),
    "av1": ("libsvtav1", "yuv420p", {"crf": "30", "g": "2", "preset": "8"}),
}


class VideoWriter:
    """One MP4 file: `add(frames)` appends uint8 [n, H, W, 3] frames; `close()` ends it."""

    def __init__(self, path: Path, fps: int, size: int, codec: str) -> None:
        encoder, pix_fmt, options = CODECS[codec]
        path.parent.mkdir(parents=True, exist_ok=True)
        self.container = av.open(str(path), "w", format="mp4")
        self.stream = self.container.add_stream(encoder, rate=fps, options=dict(options))
        self.stream.width = self.stream.height = size
        self.stream.pix_fmt = pix_fmt
        self.stream.time_base = Fraction(1, fps)
        self.frames = 0

    def add(self, frames: Iterable[np.ndarray]) -> None:
        for img in frames:
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")
            frame.pts = self.frames
            self.frames += 1
            self.container.mux(self.stream.encode(frame))

    def close(self) -> None:
        self.container.mux(self.stream.encode(None))
        self.container.close()


def video_info(path: Path) -> dict:
    """The `info` LeRobot records for a video feature, read from the file itself."""
    with av.open(str(path)) as f:
        s = f.streams.video[0]
        return {
            "video.codec": s.codec_context.codec.canonical_name,
            "video.pix_fmt": s.codec_context.pix_fmt,
            "video.is_depth_map": False,
            "video.channels": 3,
            "has_audio": bool(f.streams.audio),
        }


class FrameCursor:
    """Frames of one file in time order, decoded as they are asked for: episodes one
    after another cost one pass, and only one episode's frames are held at a time."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._open()

    def _open(self) -> None:
        try:
            self.container = av.open(str(self.path))
        except (OSError, av.FFmpegError) as e:
            raise UserError(f"video {self.path} cannot be opened ({e}): re-export it") from None
        self.frames = self.container.decode(video=0)
        self.pending: tuple[float, np.ndarray] | None = None  # read, not yet handed out
        self.time = -1.0

    def _next(self) -> tuple[float, np.ndarray] | None:
        if self.pending is not None:
            out, self.pending = self.pending, None
            return out
        try:
            frame = next(self.frames, None)
        except av.FFmpegError as e:
            raise UserError(f"video {self.path} cannot be decoded ({e}): re-export it") from None
        if frame is None:
            return None
        self.time = float(frame.pts * frame.time_base)
        return self.time, frame.to_ndarray(format="rgb24")

    def take(self, start: float, stop: float, tol: float = 1e-4) -> list[tuple[float, np.ndarray]]:
        """The frames whose timestamps lie in [start, stop), as (t, uint8 [H, W, 3])."""
        if start < self.time - tol:  # behind us: decode from the start again
            self.container.close()
            self._open()
        out = []
        while (item := self._next()) is not None:
            if item[0] >= stop - tol:
                self.pending = item  # the next episode's first frame
                break
            if item[0] >= start - tol:
                out.append(item)
        return out

    def close(self) -> None:
        self.container.close()
