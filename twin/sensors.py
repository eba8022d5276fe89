"""The twin's camera sensors: frames at the camera rate with capture timestamps, the depth
noise model, and the boundary where camera faults are injected (as on a real robot: between
the sensor and whoever reads it, never by telling the monitors).

A camera captures when a tick of its clock (k / rate_hz, sim time) has passed since its last
capture; between captures `read` returns the last frames with their old stamps, so a reader
sees frame age exactly as from real hardware. The stamp is the sim time whose state the frame
shows. Frames are read-only arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Protocol

import numpy as np

from .depth_noise import DepthNoise

Reading = tuple[np.ndarray | None, float, np.ndarray | None, float]  # rgb, stamp, depth, stamp


class CameraFault(Protocol):
    def apply(
        self, cam: str, stream: str, frame: np.ndarray | None, stamp: float, t: float
    ) -> tuple[np.ndarray | None, float]:
        """stream is "rgb" or "depth"; return the (possibly changed) frame and its stamp.
        Frames are read-only: return a new array to change one."""


def _frozen(a: np.ndarray | None) -> np.ndarray | None:
    if a is not None:
        a.flags.writeable = False
    return a


class CameraSensors:
    def __init__(
        self,
        world,
        noise: DepthNoise | Mapping[str, DepthNoise] | None = None,
        rate_hz: float = 30.0,
        seed: int = 0,
    ):
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"camera rate_hz = {rate_hz!r}: give a positive rate in Hz")
        self.world = world
        self.rate_hz = float(rate_hz)
        self.seed = int(seed)
        self.cameras = tuple(world.renderer().config.cameras)
        # One model for every camera, or one per camera (e.g. a short-range sensor on the
        # wrists, another on the head); cameras left out of a mapping get clean depth.
        if noise is None or isinstance(noise, DepthNoise):
            self.noise = dict.fromkeys(self.cameras, noise or DepthNoise())
        else:
            unknown = set(noise) - set(self.cameras)
            if unknown:
                raise ValueError(
                    f"depth noise for unknown camera(s) {sorted(unknown)}: "
                    f"use {', '.join(self.cameras)}"
                )
            self.noise = {c: noise.get(c, DepthNoise()) for c in self.cameras}
        self.faults: list[CameraFault] = []
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Forget the last frames (call after world.reset); faults stay installed."""
        if seed is not None:
            self.seed = int(seed)
        self._tick = -1
        nan = float("nan")
        self._last: dict[str, Reading] = dict.fromkeys(self.cameras, (None, nan, None, nan))

    def add_fault(self, fault: CameraFault) -> None:
        if not callable(getattr(fault, "apply", None)):
            raise ValueError("a camera fault needs an apply(cam, stream, frame, stamp, t) method")
        self.faults.append(fault)

    def clear_faults(self) -> None:
        self.faults.clear()

    def _capture(self, tick: int) -> None:
        stamp = self.world.time
        frames = self.world.render()
        for i, cam in enumerate(self.cameras):
            rgb, depth = frames[cam]
            if depth is not None:
                # One generator per (seed, camera, tick): the same noise however often read.
                rng = np.random.default_rng([self.seed, i, tick])
                depth = self.noise[cam].apply(depth, rng, rgb)
            self._last[cam] = (_frozen(rgb), stamp, _frozen(depth), stamp)

    def read(self, t: float | None = None) -> dict[str, Reading]:
        """{cam: (rgb|None, rgb_stamp, depth|None, depth_stamp)} at robot time t (default:
        the world's time), faults applied in the order they were added."""
        t = self.world.time if t is None else float(t)
        tick = math.floor(t * self.rate_hz + 1e-9)
        if tick < self._tick:  # the world was reset under us: start the clock again
            self.reset()
        if tick > self._tick:
            self._capture(tick)
            self._tick = tick
        out = {}
        for cam, (rgb, rgb_stamp, depth, depth_stamp) in self._last.items():
            for fault in self.faults:
                rgb, rgb_stamp = fault.apply(cam, "rgb", rgb, rgb_stamp, t)
                depth, depth_stamp = fault.apply(cam, "depth", depth, depth_stamp, t)
            out[cam] = (rgb, rgb_stamp, depth, depth_stamp)
        return out
