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

On the wall clock (`own_thread=True`) the cameras draw on a thread of their own
(twin/render_thread.py), as a real camera exposes and transfers beside its reader. Every
tick of the clock is still a capture with its stamp, but pixels are drawn beside the
reader only for the cameras some reader will read at that capture: `plan(due)` names
them (`due(stamp, coming)` -> cameras, `coming` the captures on their way with a camera
drawn, which its readers read first; the stack asks its readers: the policy's next
request, the monitors' checks, the recorder's image rate); without a plan every camera
is drawn.
Captures are delivered in order, each once its planned cameras are drawn, so a frame's
age includes its drawing time (a real camera's latency). A planned capture that the
thread skipped (newest wins: it was still drawing the one before) is lost (`dropped`);
a camera read at a capture it was not planned for is drawn by the reader from the
capture's copy of the state (`drawn_by_reader`: a plan that missed a read). The pixels
are the ones the caller's thread would draw for the capture; only which captures arrive,
and when, depends on the wall clock.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Collection, Mapping
from typing import Protocol

import mujoco
import numpy as np

from .depth_noise import DepthNoise
from .render_thread import Frames, RenderThread

Reading = tuple[np.ndarray | None, float, np.ndarray | None, float]  # rgb, stamp, depth, stamp
Pixels = Callable[[], np.ndarray]  # makes one frame's pixels on first call (a lazy read)
LazyReading = tuple[Pixels | None, float, Pixels | None, float]
# (capture stamp, {cam: stamp of a capture on its way with it drawn}) -> cameras read at it
DrawPlan = Callable[[float, Mapping[str, float]], Collection[str]]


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

    def plan(self, due: DrawPlan | None) -> None:
        """own_thread: `due(stamp, coming)` names the cameras a reader will read at a
        capture with this stamp (drawn beside the reader), `coming` ({cam: stamp}) the
        captures on their way with those cameras drawn; None: every camera. Ignored without a thread
        (simulated time draws what is read, when it is read)."""
        if self._thread is not None:
            self._thread.due = due

    def stats(self) -> dict[str, int | float]:
        """own_thread: captures, planned and drawn beside the reader, dropped, camera views
        the readers drew themselves (a read the plan missed), the thread's mean drawing
        time per capture; {} without a thread."""
        return self._thread.stats() if self._thread is not None else {}

    def settle(self, timeout_s: float | None = None) -> bool:
        """own_thread: wait until the thread has drawn every capture handed to it (a test,
        or a clock that waits for its cameras); True at once without a thread."""
        return self._thread is None or self._thread.settle(timeout_s)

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
            depth = self.noise[cam].apply_to_frame(depth, rgb, self.seed, i, tick)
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
        cap = self._newest if self._thread is None else self._thread.newest()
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


class ThreadCapture:
    """A capture on the wall clock: its stamp, its own copy of the state, the frames the
    camera thread drew for it, and any other camera drawn by a reader on first use."""

    def __init__(self, thread: CameraThread, tick: int, stamp: float, state: mujoco.MjData,
                 planned: tuple[str, ...]) -> None:
        self.thread, self.tick, self.stamp, self.state = thread, tick, stamp, state
        self.planned = planned  # drawn on the camera thread
        self.ready = not planned  # delivered once every planned camera is drawn
        self.lost = False  # skipped by the thread: never delivered
        self.released = False  # its state went back to the pool: no more drawing
        self._drawn: dict[str, tuple[np.ndarray | None, ...]] = {}
        cfg = thread.sensors.world.renderer().config
        self._rgb, self._depth = cfg.rgb, cfg.depth

    def frames(self, cam: str) -> tuple[np.ndarray | None, ...]:
        if cam not in self._drawn:
            self._drawn[cam] = self.thread.draw_here(self, cam)
        return self._drawn[cam]

    def drawn(self, frames: Frames) -> None:
        self._drawn.update(frames)

    def eager(self, cam: str) -> Reading:
        rgb, depth = self.frames(cam)
        return rgb, self.stamp, depth, self.stamp

    def lazy(self, cam: str) -> LazyReading | Reading:
        """Drawn frames as themselves (a reader can tell they cost nothing), the others
        as `Pixels` a reader draws."""
        if cam in self._drawn:
            return self.eager(cam)
        rgb = (lambda: self.frames(cam)[0]) if self._rgb else None
        depth = (lambda: self.frames(cam)[1]) if self._depth else None
        return rgb, self.stamp, depth, self.stamp


class CameraThread:
    """The cameras' own thread (see the module): a RenderThread with the sensors' depth
    noise as its finish hook, and the captures on their way to the reader, in order."""

    def __init__(self, sensors: CameraSensors) -> None:
        self.sensors = sensors
        self.due: DrawPlan | None = None
        world = sensors.world
        self._render = RenderThread(world.model, world.data, world.render_config,
                                    self._deliver, finish=self._finish, skipped=self._skipped,
                                    name="twin-cameras").start()
        self._cv = threading.Condition()
        self._queue: deque[ThreadCapture] = deque()  # captured, not yet delivered
        self._newest: ThreadCapture | None = None  # delivered
        self._pool: list[mujoco.MjData] = []  # states of captures no longer read
        self._counts = dict.fromkeys(("captures", "planned", "drawn_beside", "dropped",
                                      "drawn_by_reader"), 0)

    def stats(self) -> dict[str, int | float]:
        with self._cv:
            r = self._render
            mean = 1000.0 * r.draw_s / r.drawn if r.drawn else 0.0
            return {**self._counts, "draw_ms_mean": round(mean, 1)}

    def capture(self, tick: int, stamp: float) -> None:
        world = self.sensors.world
        cams = self.sensors.cameras
        with self._cv:
            self._raise()
            # A camera that a capture still on its way brings is read there first.
            coming = {c: q.stamp for q in self._queue if not (q.ready or q.lost)
                      for c in q.planned}
        if self.due is not None:
            wanted = set(self.due(stamp, coming))
            cams = tuple(c for c in cams if c in wanted)
        state = self._pool.pop() if self._pool else mujoco.MjData(world.model)
        mujoco.mj_copyData(state, world.model, world.data)
        cap = ThreadCapture(self, tick, stamp, state, cams)
        first = self._newest is None and not self._queue
        with self._cv:
            self._queue.append(cap)
            self._counts["captures"] += 1
            self._counts["planned"] += int(bool(cams))
        if cams:
            self._render.capture(stamp, cams, tick)
            if first:  # a camera is on before its reader starts: the first frame of an
                # episode is waited for (its reader's clock has not begun)
                with self._cv:  # (a failing render thread sets `error`, not this lock)
                    while not (cap.ready or cap.lost or self._render.error):
                        self._cv.wait(0.1)
                    self._raise()

    def newest(self) -> ThreadCapture | None:
        """The newest delivered capture (the ones before it go back to the pool). Captures
        arrive in order, and one with frames drawn for a reader stops the delivery at this
        read, so that it is the newest frame for at least one step: the reader it was
        drawn for reads it (a newer one would have none of its pixels)."""
        with self._cv:
            self._raise()
            while self._queue and (self._queue[0].ready or self._queue[0].lost):
                cap = self._queue.popleft()
                if cap.lost:
                    self._release(cap)
                    continue
                if self._newest is not None:
                    self._release(self._newest)
                self._newest = cap
                if cap.planned:
                    break
            return self._newest

    def draw_here(self, cap: ThreadCapture, cam: str) -> tuple[np.ndarray | None, ...]:
        """A camera the plan did not draw at this capture, drawn on the reader's thread."""
        if cap.released:
            raise RuntimeError(
                f"{cam}: the pixels of the capture at t = {cap.stamp:.3f} s were asked for "
                "after a newer one was delivered: read a frame's pixels in the step that read it"
            )
        with self._cv:
            self._counts["drawn_by_reader"] += 1
        sensors = self.sensors
        rgb, depth = sensors.world.renderer().render_camera(cap.state, cam)
        return sensors.finish(cam, sensors.cameras.index(cam), cap.tick, rgb, depth)

    def settle(self, timeout_s: float | None) -> bool:
        return self._render.idle(timeout_s)

    def reset(self) -> None:
        """Forget every capture; a drawing in progress is finished but not delivered."""
        self._render.idle(timeout_s=30.0)
        with self._cv:
            for cap in self._queue:
                self._release(cap)
            self._queue.clear()
            if self._newest is not None:
                self._release(self._newest)
            self._newest = None
            self._counts = dict.fromkeys(self._counts, 0)

    def close(self) -> None:
        self._render.stop()

    def _release(self, cap: ThreadCapture) -> None:
        if not cap.released:
            cap.released = True
            self._pool.append(cap.state)

    def _raise(self) -> None:
        if self._render.error:
            raise RuntimeError(f"the twin's camera thread failed: {self._render.error}")

    def _find(self, tick: int) -> ThreadCapture | None:
        return next((c for c in self._queue if c.tick == tick), None)

    # ---- on the render thread ---------------------------------------------------------------

    def _finish(self, cam: str, tick: int, rgb: np.ndarray | None,
                depth: np.ndarray | None) -> tuple[np.ndarray | None, ...]:
        return self.sensors.finish(cam, self.sensors.cameras.index(cam), tick, rgb, depth)

    def _deliver(self, frames: Frames, stamp: float, tick: int) -> None:
        with self._cv:
            cap = self._find(tick)
            if cap is not None:  # else: from before a reset
                cap.drawn(frames)
                cap.ready = True
                self._counts["drawn_beside"] += 1
            self._cv.notify_all()

    def _skipped(self, tick: int) -> None:
        """The capture of `tick` was replaced by the newest (which draws its cameras too)."""
        with self._cv:
            cap = self._find(tick)
            if cap is not None:
                cap.lost = True
                self._counts["dropped"] += 1
                newest = self._queue[-1]
                newest.planned = tuple(c for c in self.sensors.cameras
                                       if c in newest.planned or c in cap.planned)
            self._cv.notify_all()
