"""The twin's camera sensors: frames at the camera rate with capture timestamps, the depth
noise model, and the boundary where camera faults are injected (as on a real robot: between
the sensor and whoever reads it, never by telling the monitors).

A camera captures when a tick of its clock (k / rate_hz, sim time) has passed since its last
capture; between captures `read` returns the last frames with their old stamps, so a reader
sees frame age exactly as from real hardware. The stamp is the sim time whose state the frame
shows. Frames are read-only arrays.

Pixels are the twin's dearest part (a software renderer draws every view; the size of the
view costs little). `read(lazy=True)` keeps the clock and the stamps but makes a frame's
pixels only when a reader asks for them: a capture keeps a copy of the state it shows
(`mj_copyData`, ~0.05 ms), and each camera is drawn, and its depth noised, on first use, to
the same pixels an eager read gives. Only the newest capture can still be drawn: a reader
asks in the step that read the frame. Camera faults need the pixels, so with any fault
installed reads are eager.

On the wall clock (`own_thread=True`) the cameras draw on a thread of their own, as a real
camera exposes and transfers beside its reader: a capture hands a copy of its state to
that thread, which draws every camera, noises the depth and delivers the frames; `read`
returns the newest delivered capture with its capture stamp (so a frame's age includes
its drawing time, as a real camera's latency), and a capture that finds the thread still
drawing the one before is dropped (`dropped` counts them). The pixels of a capture are
the ones the caller's thread would draw for it; only which captures arrive, and when,
depends on the wall clock.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping
from typing import Protocol

import mujoco
import numpy as np

from .depth_noise import DepthNoise
from .render import CameraRenderer

Reading = tuple[np.ndarray | None, float, np.ndarray | None, float]  # rgb, stamp, depth, stamp
Pixels = Callable[[], np.ndarray]  # makes one frame's pixels on first call (a lazy read)
LazyReading = tuple[Pixels | None, float, Pixels | None, float]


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
        own_thread: bool = False,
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
        # The state a capture shows: one copy, reused (only the newest capture is drawn).
        self.state = mujoco.MjData(world.model)
        self._thread = CameraThread(self) if own_thread else None
        self.reset()

    @property
    def dropped(self) -> int:
        """Captures dropped because the camera thread was still drawing (own_thread only)."""
        return self._thread.dropped if self._thread is not None else 0

    def reset(self, seed: int | None = None) -> None:
        """Forget the last frames (call after world.reset); faults stay installed."""
        if seed is not None:
            self.seed = int(seed)
        self._tick = -1
        nan = float("nan")
        self._empty: dict[str, Reading] = dict.fromkeys(self.cameras, (None, nan, None, nan))
        self._newest: Capture | None = None
        if self._thread is not None:
            self._thread.reset()

    def close(self) -> None:
        """Stop the camera thread (and free its renderer); reads after this are refused."""
        if self._thread is not None:
            self._thread.close()

    def add_fault(self, fault: CameraFault) -> None:
        if not callable(getattr(fault, "apply", None)):
            raise ValueError("a camera fault needs an apply(cam, stream, frame, stamp, t) method")
        self.faults.append(fault)

    def clear_faults(self) -> None:
        self.faults.clear()

    def _capture(self, tick: int) -> None:
        if self._thread is not None:
            self._thread.capture(tick, self.world.time)
        else:
            self._newest = Capture(self, tick, self.world.time)

    def draw(self, cam: str, i: int, capture: Capture) -> tuple[np.ndarray | None, ...]:
        """Draw one camera of a capture and noise its depth (the capture caches it)."""
        if capture is not self._newest:
            raise RuntimeError(
                f"{cam}: the pixels of the capture at t = {capture.stamp:.3f} s were asked for "
                "after the next capture: read a frame's pixels in the step that read it"
            )
        rgb, depth = self.world.renderer().render_camera(capture.state, cam)
        return self.finish(cam, i, capture.tick, rgb, depth)

    def finish(self, cam: str, i: int, tick: int, rgb: np.ndarray | None,
               depth: np.ndarray | None) -> tuple[np.ndarray | None, ...]:
        """A drawn camera's frames as delivered: depth noised, both read-only."""
        if depth is not None:
            # One generator per (seed, camera, tick): the same noise however often read.
            rng = np.random.default_rng([self.seed, i, tick])
            depth = self.noise[cam].apply(depth, rng, rgb)
        return _frozen(rgb), _frozen(depth)

    def _advance_clock(self, t: float) -> None:
        tick = math.floor(t * self.rate_hz + 1e-9)
        if tick < self._tick:  # the world was reset under us: start the clock again
            self.reset()
        if tick > self._tick:
            self._capture(tick)
            self._tick = tick

    def read(self, t: float | None = None, lazy: bool = False) -> dict[str, Reading]:
        """{cam: (rgb|None, rgb_stamp, depth|None, depth_stamp)} at robot time t (default:
        the world's time), faults applied in the order they were added. `lazy=True` (and
        no fault installed): each frame is a `Pixels` callable instead (see the module)."""
        t = self.world.time if t is None else float(t)
        self._advance_clock(t)
        cap = self._newest if self._thread is None else self._thread.delivered()
        if lazy and not self.faults:
            return {cam: cap.lazy(cam) for cam in self.cameras} if cap else dict(self._empty)
        out = {}
        for cam in self.cameras:
            rgb, rgb_stamp, depth, depth_stamp = cap.eager(cam) if cap else self._empty[cam]
            for fault in self.faults:
                rgb, rgb_stamp = fault.apply(cam, "rgb", rgb, rgb_stamp, t)
                depth, depth_stamp = fault.apply(cam, "depth", depth, depth_stamp, t)
            out[cam] = (rgb, rgb_stamp, depth, depth_stamp)
        return out


class Capture:
    """One tick of the camera clock: its stamp, a copy of the state it shows, and each
    camera's frames once drawn."""

    def __init__(self, sensors: CameraSensors, tick: int, stamp: float) -> None:
        self.sensors, self.tick, self.stamp = sensors, tick, stamp
        world = sensors.world
        self.state = sensors.state
        mujoco.mj_copyData(self.state, world.model, world.data)
        self._drawn: dict[str, tuple[np.ndarray | None, ...]] = {}
        cfg = world.renderer().config
        self._rgb, self._depth = cfg.rgb, cfg.depth

    def frames(self, cam: str) -> tuple[np.ndarray | None, ...]:
        if cam not in self._drawn:
            i = self.sensors.cameras.index(cam)
            self._drawn[cam] = self.sensors.draw(cam, i, self)
        return self._drawn[cam]

    def eager(self, cam: str) -> Reading:
        rgb, depth = self.frames(cam)
        return rgb, self.stamp, depth, self.stamp

    def lazy(self, cam: str) -> LazyReading:
        rgb = (lambda: self.frames(cam)[0]) if self._rgb else None
        depth = (lambda: self.frames(cam)[1]) if self._depth else None
        return rgb, self.stamp, depth, self.stamp


class Delivered:
    """A capture drawn on the camera thread: every camera's frames, ready."""

    def __init__(self, stamp: float, frames: dict[str, tuple[np.ndarray | None, ...]]) -> None:
        self.stamp, self._frames = stamp, frames

    def eager(self, cam: str) -> Reading:
        rgb, depth = self._frames[cam]
        return rgb, self.stamp, depth, self.stamp

    def lazy(self, cam: str) -> Reading:  # drawn already: the frames themselves
        return self.eager(cam)


class CameraThread:
    """The cameras' own thread (see the module): one capture drawing at a time, into a
    renderer (and GL context) that lives and dies on this thread."""

    def __init__(self, sensors: CameraSensors) -> None:
        self.sensors = sensors
        self.dropped = 0
        self._state = mujoco.MjData(sensors.world.model)  # the capture being drawn
        self._job: tuple[int, float, int] | None = None  # tick, stamp, generation
        self._generation = 0  # bumped at reset: a drawing from before it is not delivered
        self._delivered: Delivered | None = None
        self._closing = False
        self._error: BaseException | None = None
        self._cv = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="twin-cameras", daemon=True)
        self._thread.start()

    def capture(self, tick: int, stamp: float) -> None:
        with self._cv:
            self._raise()
            if self._job is not None:  # still drawing the one before: this frame is lost
                self.dropped += 1
                return
            world = self.sensors.world
            mujoco.mj_copyData(self._state, world.model, world.data)
            self._job = (tick, stamp, self._generation)
            self._cv.notify_all()
            if self._delivered is None:  # a camera is on before its reader starts: the
                # first frame of an episode is waited for (its reader's clock has not begun)
                self._cv.wait_for(lambda: self._job is None or self._error is not None)
                self._raise()

    def delivered(self) -> Delivered | None:
        with self._cv:
            self._raise()
            return self._delivered

    def reset(self) -> None:
        """Forget delivered frames; a drawing in progress is finished but not delivered."""
        with self._cv:
            self._generation += 1
            self._delivered = None
            self.dropped = 0
            self._cv.wait_for(lambda: self._job is None or self._error is not None)

    def close(self) -> None:
        with self._cv:
            self._closing = True
            self._cv.notify_all()
        self._thread.join(timeout=10.0)

    def _raise(self) -> None:
        if self._error is not None:
            raise RuntimeError(f"the twin's camera thread failed: {self._error}") from self._error

    def _run(self) -> None:
        sensors = self.sensors
        renderer = None
        try:
            world = sensors.world
            renderer = CameraRenderer(world.model, world.render_config)
            while True:
                with self._cv:
                    self._cv.wait_for(lambda: self._job is not None or self._closing)
                    if self._closing:
                        return
                    tick, stamp, generation = self._job
                frames = {}
                views = renderer.render(self._state)  # GIL released while it draws
                for i, cam in enumerate(sensors.cameras):
                    frames[cam] = sensors.finish(cam, i, tick, *views[cam])
                with self._cv:
                    if generation == self._generation:
                        self._delivered = Delivered(stamp, frames)
                    self._job = None
                    self._cv.notify_all()
        except BaseException as e:  # surfaced on the reader's thread at its next read
            with self._cv:
                self._error, self._job = e, None
                self._cv.notify_all()
        finally:
            if renderer is not None:
                renderer.close()
