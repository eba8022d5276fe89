"""The twin's cameras drawn on a thread of their own, from copies of the state.

For a consumer on the wall clock (the emulated robot): the physics thread takes a copy of
the state when a frame is due (`capture`: one mj_copyData, a fraction of a millisecond)
and goes on stepping; this thread draws the cameras asked for from that copy and hands the
frames to `deliver`. MuJoCo releases the GIL while it steps and draws, so on two cores the
two overlap. A capture taken while the previous one is still being drawn replaces it: a
slow renderer skips frames, it never queues them nor holds the physics back. The GL
context is made on this thread (a context is current on one thread only).

Depth is noised with the twin's depth noise model (`DepthNoise`), one generator per
(seed, camera, capture), as `twin.sensors` does, so that it reads like a depth camera's.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from .depth_noise import DepthNoise
from .render import CameraRenderer, RenderConfig

# deliver(camera, rgb uint8[H,W,3] | None, depth float32[H,W] metres | None, stamp)
Deliver = Callable[[str, np.ndarray | None, np.ndarray | None, float], None]


class RenderThread:
    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: RenderConfig,
                 deliver: Deliver, noise: DepthNoise | None = None, seed: int = 0):
        """`data`: the state the physics steps (copied at each capture)."""
        self.model, self.data, self.config, self.deliver = model, data, config, deliver
        self.noise = noise or DepthNoise()
        self.seed = int(seed)
        self.drawn = 0  # captures drawn
        self.skipped = 0  # captures replaced before they were drawn
        self.error = ""  # why the thread stopped, if it failed
        self._spare, self._pending = mujoco.MjData(model), mujoco.MjData(model)
        self._job: tuple[int, float, tuple[str, ...]] | None = None  # (tick, stamp, cameras)
        self._ticks = 0
        self._cv = threading.Condition()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="twin-render", daemon=True)

    def start(self) -> RenderThread:
        self._thread.start()
        return self

    def stop(self, wait_s: float = 2.0) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout=wait_s)

    def capture(self, stamp: float, cameras: Sequence[str]) -> None:
        """Physics thread: copy the state for a frame of `cameras` stamped `stamp`."""
        cams = tuple(c for c in cameras if c in self.config.cameras)
        if not cams:
            return
        mujoco.mj_copyData(self._spare, self.model, self.data)
        with self._cv:
            if self._job is not None:
                self.skipped += 1
            self._spare, self._pending = self._pending, self._spare
            self._ticks += 1
            self._job = (self._ticks, float(stamp), cams)
            self._cv.notify()

    def _run(self) -> None:
        try:
            renderer = CameraRenderer(self.model, self.config)
        except Exception as e:  # no GL here: say so, draw nothing
            self.error = f"renderer: {e}"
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
                self._draw(renderer, drawing, tick, stamp, cams)
                self.drawn += 1
        finally:
            renderer.close()

    def _draw(self, renderer: CameraRenderer, data: mujoco.MjData, tick: int, stamp: float,
              cams: tuple[str, ...]) -> None:
        # one scene for all cameras, then each view asked for
        frames = renderer.render(data, cams)
        for cam in cams:
            rgb, depth = frames[cam]
            if depth is not None:
                i = self.config.cameras.index(cam)
                rng = np.random.default_rng([self.seed, i, tick])
                depth = self.noise.apply(depth, rng, rgb)
            self.deliver(cam, rgb, depth, stamp)
