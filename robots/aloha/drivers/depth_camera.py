"""Depth cameras for the driver, on their own threads: the newest depth frame (float32
metres, 0 mm = no reading -> NaN) with its stamp, behind the same `Camera` face as the
OpenCV colour camera (camera.py).

- `StreamDepthCamera`: a 16-bit depth video that FFmpeg opens (PyAV), e.g. the emulated
  robot's FFV1 gray16le streams (emulator/depth_stream.py) or a recorded file; a stream
  that ends goes stale (its stamp ages) while the thread reopens it.
- `RealSenseCamera`: an Intel RealSense (ALOHA's wrist D405) through pyrealsense2 (not a
  dependency: install it on the robot's computer), depth aligned to its colour stream
  (`rs.align`), both streams with their grab stamp; colour comes from it too.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np

from robots.aloha.driver import CameraReading, DriverError
from robots.aloha.drivers.camera import CameraThread

MM = 0.001


def depth_metres(mm: np.ndarray) -> np.ndarray:
    """uint16 millimetres -> float32 metres, NaN where the camera had no reading (0)."""
    d = mm.astype(np.float32) * MM
    d[mm == 0] = np.nan
    return d


class StreamDepthCamera(CameraThread):
    def __init__(self, source: str, size: tuple[int, int] | None = None,
                 reopen_s: float = 0.5, timeout_s: float = 2.0):
        super().__init__(f"depth-{source}")
        self.source, self.size = source, tuple(size) if size else None  # (width, height)
        self.reopen_s, self.timeout_s = reopen_s, timeout_s

    def _run(self) -> None:
        import av  # the stack's dependency; imported here so the colour path needs nothing

        while not self._stop.is_set():
            try:
                # no analysis of the stream's first seconds: frames are wanted at once;
                # reads bounded (0.5 s) so that stop() finds the thread out of FFmpeg
                with av.open(self.source, options={"analyzeduration": "0"},
                             timeout=(self.timeout_s, 0.5)) as container:
                    for frame in container.decode(video=0):
                        stamp = time.monotonic()
                        mm = frame.to_ndarray()
                        if mm.dtype != np.uint16 or mm.ndim != 2:
                            self.last_error = (f"{self.source}: not 16-bit depth "
                                               f"({frame.format.name})")
                            break
                        depth = depth_metres(self._resized(mm))
                        self._publish(CameraReading(None, float("nan"), depth, stamp))
                        if self._stop.is_set():
                            return
            except (OSError, av.error.FFmpegError) as e:
                self.last_error = f"{self.source}: {e}"
            self.failures += 1
            self._stop.wait(self.reopen_s)

    def _resized(self, mm: np.ndarray) -> np.ndarray:
        if self.size is None or (mm.shape[1], mm.shape[0]) == self.size:
            return mm
        import cv2  # nearest: depth must not blend a near edge with the far wall behind it

        return cv2.resize(mm, self.size, interpolation=cv2.INTER_NEAREST)


class RealSenseCamera(CameraThread):
    """A RealSense's colour and depth, depth aligned to colour (pyrealsense2)."""

    def __init__(self, serial: str, width: int = 640, height: int = 480, fps: int = 30,
                 size: tuple[int, int] | None = None):
        try:
            import pyrealsense2 as rs
        except ImportError:
            raise DriverError(f"camera realsense:{serial} needs pyrealsense2: "
                              "pip install pyrealsense2 on the robot's computer") from None
        super().__init__(f"realsense-{serial}")
        self.rs, self.serial = rs, serial
        self.width, self.height, self.fps = width, height, fps
        self.size = tuple(size) if size else None

    def _run(self) -> None:
        rs = self.rs
        while not self._stop.is_set():
            pipe, cfg = rs.pipeline(), rs.config()
            cfg.enable_device(self.serial)
            cfg.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
            cfg.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, self.fps)
            try:
                profile = pipe.start(cfg)
                scale = profile.get_device().first_depth_sensor().get_depth_scale()  # m/unit
                align = rs.align(rs.stream.color)
                while not self._stop.is_set():
                    got = align.process(pipe.wait_for_frames(1000))
                    stamp = time.monotonic()
                    rgb = np.asanyarray(got.get_color_frame().get_data()).copy()
                    units = np.asanyarray(got.get_depth_frame().get_data())
                    depth = units.astype(np.float32) * np.float32(scale)
                    depth[units == 0] = np.nan
                    rgb, depth = self._resized(rgb, depth)
                    self._publish(CameraReading(rgb, stamp, depth, stamp))
            except RuntimeError as e:  # pyrealsense2's errors: unplugged, no frame in time
                self.last_error = f"realsense:{self.serial}: {e}"
            finally:
                with contextlib.suppress(RuntimeError):
                    pipe.stop()
            self.failures += 1
            self._stop.wait(0.5)

    def _resized(self, rgb: np.ndarray, depth: np.ndarray):
        if self.size is None or (rgb.shape[1], rgb.shape[0]) == self.size:
            return rgb, depth
        import cv2

        return (cv2.resize(rgb, self.size, interpolation=cv2.INTER_AREA),
                cv2.resize(depth, self.size, interpolation=cv2.INTER_NEAREST))
