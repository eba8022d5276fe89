"""Which camera frames a recording keeps: a recorder setting (`configs/recording.yaml`).

The policy's own input is kept with every chunk (`/policy/input`); the cameras' frames at
full size are kept for the cameras and at the rate named here, by default the head camera
at 5 Hz: what a reviewer looks at, without paying the twin's renderer for every frame of
every camera. `image_hz: null` keeps every capture of the cameras named.

Runs on the loop's thread, in the step that read the frames: only there can a twin still
make a frame's pixels (twin/sensors.py), and the writer thread must get plain arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from robots.aloha.interface import Observation

# (camera, "rgb" | "depth") -> (the frame, None for a dropout; its capture stamp)
Frames = dict[tuple[str, str], tuple[np.ndarray | None, float]]


@dataclass
class RecordingConfig:
    image_hz: float | None = 5.0  # full-size camera frames kept at most this often; None: all
    image_cameras: list[str] | None = field(default_factory=lambda: ["cam_high"])  # None: all
    # a local CoRE-VLA reports every Euler step's and draw's routing (docs/routing.md)
    routing_trace: bool = True

    def __post_init__(self) -> None:
        if self.image_hz is not None and not (math.isfinite(self.image_hz)
                                              and self.image_hz > 0):
            raise ValueError(f"image_hz = {self.image_hz!r}: give a rate in Hz > 0, or null "
                             "for every frame")


class FramePicker:
    """Per camera stream: the frames due (new, and at least 1/image_hz after the last
    kept), as arrays; a dropout after a kept frame too (the recording clears it)."""

    def __init__(self, cfg: RecordingConfig, camera_period_s: float) -> None:
        self.cfg = cfg
        self.slack = 0.5 * camera_period_s  # a 30 Hz camera kept at 5 Hz: every 6th frame
        self._kept: dict[tuple[str, str], float] = {}  # (cam, stream) -> stamp; NaN: cleared

    def pick(self, obs: Observation) -> Frames:
        out: Frames = {}
        for cam, frame in obs.cams.items():
            if self.cfg.image_cameras is not None and cam not in self.cfg.image_cameras:
                continue
            for stream, stamp in (("rgb", frame.rgb_stamp), ("depth", frame.depth_stamp)):
                if self._due(cam, stream, frame.arrived(stream), stamp):
                    image = frame.rgb if stream == "rgb" else frame.depth
                    out[(cam, stream)] = (image, stamp)
        return out

    def cameras_due(self, stamp: float, cameras: Sequence[str],
                    coming: Mapping[str, float]) -> set[str]:
        """Which of `cameras` would have their frame stamped `stamp` kept (pure: the twin
        on the wall clock asks before the frame arrives, to draw it ahead); `coming`:
        {cam: stamp} of a frame of that camera that arrives before it."""
        keep = self.cfg.image_cameras
        return {c for c in cameras if (keep is None or c in keep) and any(
            self._would_keep(self._kept.get((c, s), math.nan), stamp, coming.get(c))
            for s in ("rgb", "depth"))}

    def _would_keep(self, last: float, stamp: float, after: float | None) -> bool:
        if after is not None and self._would_keep(last, after, None):
            return self._spaced(after, stamp)  # that one is kept first
        return math.isnan(last) or self._spaced(last, stamp)

    def _spaced(self, last: float, stamp: float) -> bool:
        hz = self.cfg.image_hz
        return stamp > last and (hz is None or stamp - last >= 1.0 / hz - self.slack)

    def _due(self, cam: str, stream: str, arrived: bool, stamp: float) -> bool:
        key = (cam, stream)
        last = self._kept.get(key, math.nan)
        if not arrived:
            self._kept[key] = math.nan
            return not math.isnan(last)
        if not math.isnan(last) and not self._spaced(last, stamp):
            return False
        self._kept[key] = stamp
        return True
