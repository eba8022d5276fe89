"""The twin's cameras drawn on a thread of their own, from copies of the state: the one
render thread of the twin, for every consumer on the wall clock (the twin's own cameras
under `--realtime`, twin/sensors.py; the emulated robot's cameras).

The physics thread takes a copy of the state when a frame is due (`capture`: one
mj_copyData, a fraction of a millisecond) and goes on stepping; this thread draws the
cameras asked for from that copy, passes each camera's frames through the consumer's
`finish` hook (its depth noise) and hands the capture's frames to `deliver`. MuJoCo
releases the GIL while it steps and draws, so on two cores the two overlap. Newest wins:
a capture taken while the previous one is still waiting to be drawn replaces it (that one
is `skipped`), so a slow renderer skips frames, it never queues them nor holds the physics
back; the capture that replaces a waiting one draws that one's cameras too, so a camera
asked for is never lost to a newer capture that did not ask for it. The GL context is made
on this thread (a context is current on one thread only).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from .render import CameraRenderer, RenderConfig

Frames = dict[str, tuple[np.ndarray | None, np.ndarray | None]]  # cam -> (rgb, depth)
# finish(camera, tick, rgb, depth) -> (rgb, depth): a camera's frames as delivered
Finish = Callable[[str, int, np.ndarray | None, np.ndarray | None],
                  tuple[np.ndarray | None, np.ndarray | None]]
# deliver(frames, stamp, tick), on this thread, once per capture drawn
Deliver = Callable[[Frames, float, int], None]
# skipped(tick): a capture replaced before it was drawn (its consumer may be waiting on it)
Skipped = Callable[[int], None]


class RenderThread:
    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: RenderConfig,
                 deliver: Deliver, finish: Finish | None = None, skipped: Skipped | None = None,
                 name: str = "twin-render"):
        """`data`: the state the physics steps (copied at each capture)."""
        self.model, self.data, self.config = model, data, config
        self._deliver, self._finish, self._on_skip = deliver, finish, skipped
        self.drawn = 0  # captures drawn
        self.skipped = 0  # captures replaced before they were drawn
        self.draw_s = 0.0  # time spent drawing them (and finishing: the depth noise)
        self.error = ""  # why the thread stopped, if it failed
        self._spare, self._pending = mujoco.MjData(model), mujoco.MjData(model)
        self._job: tuple[int, float, tuple[str, ...]] | None = None  # (tick, stamp, cameras)
        self._busy = False  # drawing a job
        self._ticks = 0
        self._cv = threading.Condition()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> RenderThread:
        self._thread.start()
        return self

    def stop(self, wait_s: float = 10.0) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout=wait_s)

    def capture(self, stamp: float, cameras: Sequence[str], tick: int | None = None) -> bool:
        """Physics thread: copy the state for a frame of `cameras` stamped `stamp` (`tick`: the
        camera clock's, for the finish hook; default a count of captures). False when none
        of the cameras is drawn here (nothing taken)."""
        cams = tuple(c for c in cameras if c in self.config.cameras)
        if not cams:
            return False
        mujoco.mj_copyData(self._spare, self.model, self.data)
        with self._cv:
            replaced = self._job
            self._spare, self._pending = self._pending, self._spare
            self._ticks += 1
            if replaced is not None:  # its cameras come along with this newer capture
                self.skipped += 1
                cams += tuple(c for c in replaced[2] if c not in cams)
                cams = tuple(c for c in self.config.cameras if c in cams)
            self._job = (self._ticks if tick is None else int(tick), float(stamp), cams)
            self._cv.notify_all()
        if replaced is not None and self._on_skip is not None:
            self._on_skip(replaced[0])
        return True

    @property
    def busy(self) -> bool:
        """Drawing a capture now."""
        return self._busy

    def idle(self, timeout_s: float | None = None) -> bool:
        """Wait until nothing is waiting or being drawn (or the thread stopped)."""
        with self._cv:
            return self._cv.wait_for(
                lambda: (self._job is None and not self._busy) or self._stop or self.error
                or not self._thread.is_alive(), timeout=timeout_s)

    def _run(self) -> None:
        try:
            renderer = CameraRenderer(self.model, self.config)
        except Exception as e:  # no GL here: say so, draw nothing
            with self._cv:
                self.error = f"renderer: {e}"
                self._cv.notify_all()
            return
        drawing = mujoco.MjData(self.model)
        try:
            while True:
                with self._cv:
                    self._cv.wait_for(lambda: self._stop or self._job is not None)
                    if self._stop:
                        return
                    (tick, stamp, cams), self._job = self._job, None
                    drawing, self._pending = self._pending, drawing
                    self._busy = True
                t0 = time.perf_counter()
                try:
                    self._draw(renderer, drawing, tick, stamp, cams)
                finally:
                    with self._cv:
                        self.drawn += 1
                        self.draw_s += time.perf_counter() - t0
                        self._busy = False
                        self._cv.notify_all()
        except Exception as e:  # the consumer sees `error` (and waits no longer)
            with self._cv:
                self.error = f"{type(e).__name__}: {e}"
                self._cv.notify_all()
        finally:
            renderer.close()

    def _draw(self, renderer: CameraRenderer, data: mujoco.MjData, tick: int, stamp: float,
              cams: tuple[str, ...]) -> None:
        frames = renderer.render(data, cams)  # one scene for all cameras, then each view
        if self._finish is not None:
            frames = {cam: self._finish(cam, tick, *frames[cam]) for cam in cams}
        self._deliver(frames, stamp, tick)
