"""The twin's cameras as the emulated robot's (the `Cameras` face of cameras.py): drawn on a
render thread of their own from copies of the twin's state (TwinBackend.render_thread), so
the physics loop never waits for pixels; depth noised with the twin's depth-camera model."""

from __future__ import annotations

from robots.aloha.emulator.cameras import Publish


class TwinCameras:
    def __init__(self, twin, names: tuple[str, ...], size: int, depth: bool, seed: int = 0):
        """`twin`: a connected TwinBackend (the physics behind the followers)."""
        self.twin, self.names, self.depth = twin, tuple(names), bool(depth)
        self.size, self.seed = int(size), seed
        self._thread = None

    def start(self, publish: Publish) -> None:
        self._thread = self.twin.render_thread(self.names, self.size, self.depth, publish,
                                               seed=self.seed).start()

    def capture(self, stamp: float, cameras: tuple[str, ...]) -> None:
        if self._thread is not None:
            self._thread.capture(stamp, cameras)

    def stop(self) -> None:
        if self._thread is not None:
            self._thread.stop()

    @property
    def stats(self) -> dict[str, int | str]:
        t = self._thread
        return {} if t is None else {"drawn": t.drawn, "skipped": t.skipped, "error": t.error}
