"""A fake ALOHA at the driver boundary: servos that go to what is written, seeded cameras.

It behaves as hardware would where the real backend cares: positions in hardware units
(the gripper as the Interbotix motor angle), monotonic capture stamps, a bus that can stop
answering (`hang()`), fail (`fail_next`), or never open.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from robots.aloha.description import load_description
from robots.aloha.driver import CameraReading, DriverError, JointReading


class FakeDriver:
    def __init__(
        self,
        device: str = "fake0",
        seed: int = 0,
        open_error: str = "",
        image_size: tuple[int, int] = (48, 64),
    ):
        self.device = device
        self.rng = np.random.default_rng(seed)
        self.open_error = open_error
        self.image_size = image_size
        desc = load_description()
        self.positions = desc.to_native(desc.home, "real")  # hardware units
        self.written: list[np.ndarray] = []
        self.opened = False
        self.closed = 0
        self.fail_next = ""  # the next call raises DriverError with this text
        self._release = threading.Event()
        self._release.set()

    # the boundary -------------------------------------------------------------------------
    def open(self) -> None:
        if self.open_error:
            raise DriverError(self.open_error)
        self.opened = True

    def read_joints(self) -> JointReading:
        self._bus()
        return JointReading(self.positions.copy(), np.zeros(14), time.monotonic())

    def read_camera(self, name: str) -> CameraReading:
        self._bus()
        h, w = self.image_size
        rgb = self.rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        depth = self.rng.uniform(0.2, 1.5, (h, w)).astype(np.float32)
        t = time.monotonic()
        return CameraReading(rgb, t, depth, t)

    def write_joints(self, q: np.ndarray) -> None:
        self._bus()
        self.written.append(np.array(q, dtype=np.float64))
        self.positions = np.array(q, dtype=np.float64)  # ideal servos: there at once

    def close(self) -> None:
        self.closed += 1

    # test controls --------------------------------------------------------------------------
    def hang(self) -> None:
        """Every call from now blocks (a bus that stopped answering) until `resume()`."""
        self._release.clear()

    def resume(self) -> None:
        self._release.set()

    def _bus(self) -> None:
        if self.fail_next:
            text, self.fail_next = self.fail_next, ""
            raise DriverError(text)
        self._release.wait(timeout=5.0)


class SlowOpenDriver(FakeDriver):
    """A device that never finishes opening (a powered-off arm)."""

    def open(self) -> None:
        time.sleep(1.0)
