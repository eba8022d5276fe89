"""The driver boundary: where a vendor SDK (Interbotix, AgileX, a ROS bridge) plugs in.

A driver speaks hardware units: arm joints in radians, each gripper in the unit of
`grippers.real` in the description (Interbotix: the gripper motor angle in radians). The real
backend maps to the stack's units, checks every command, and calls the driver only through
`Channel`s, so a driver that stops answering is a missed reply and then a lost link, never a
hung control loop.

Timestamps: stamps a driver returns are `time.monotonic()` seconds at capture (convert the
SDK's clock if it has its own), so they compare with the backend's `now()`.
"""

from __future__ import annotations

import importlib
import queue
import threading
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np


class DriverError(Exception):
    """The hardware refused or failed an operation (the message says which and why)."""


@dataclass
class JointReading:
    positions: np.ndarray  # float64[14], hardware units, joint-vector order
    velocities: np.ndarray  # float64[14], hardware units per second
    stamp: float  # monotonic seconds at capture


@dataclass
class CameraReading:
    rgb: np.ndarray | None  # uint8 H x W x 3
    rgb_stamp: float
    depth: np.ndarray | None = None  # float32 H x W metres (convert uint16 mm in the driver)
    depth_stamp: float = float("nan")


class Driver(Protocol):
    """What the real backend needs from the hardware. Calls may block; the backend bounds them."""

    def open(self) -> None:
        """Connect to the device (torque on, cameras streaming); raise DriverError if it cannot."""

    def read_joints(self) -> JointReading: ...

    def read_camera(self, name: str) -> CameraReading | None:
        """The newest frames of camera `name` (cam_high, cam_left_wrist, cam_right_wrist)."""

    def write_joints(self, q: np.ndarray) -> None:
        """Position targets, float64[14] in hardware units."""

    def close(self) -> None: ...


@runtime_checkable
class LeaderArms(Protocol):
    """A driver that also reads the leader arms a teleoperator moves (same units as the
    followers' joints, the leader gripper calibrated onto the follower's range)."""

    def read_leaders(self) -> JointReading: ...


DRIVER_METHODS = ("open", "read_joints", "read_camera", "write_joints", "close")


def load_driver(spec: str, device: str, args: dict[str, Any]) -> Driver:
    """Instantiate `package.module:ClassName` as `ClassName(device=device, **args)`."""
    module_name, sep, cls_name = spec.partition(":")
    if not sep or not module_name or not cls_name:
        raise ValueError(f"driver '{spec}' is malformed: write it as package.module:ClassName")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ValueError(
            f"driver module '{module_name}' cannot be imported ({e}): install its SDK"
        ) from None
    cls = getattr(module, cls_name, None)
    if cls is None:
        raise ValueError(f"driver module '{module_name}' has no class '{cls_name}'")
    # A Protocol is not checked at runtime: say which method is missing now, not mid-run.
    missing = [m for m in DRIVER_METHODS if not callable(getattr(cls, m, None))]
    if missing:
        raise ValueError(f"driver '{spec}' has no {missing[0]}(): it must implement "
                         f"{', '.join(DRIVER_METHODS)} (robots/aloha/driver.py: Driver)")
    return cls(device=device, **args)


class _Call:
    def __init__(self, fn, args):
        self.fn, self.args = fn, args
        self.done = threading.Event()
        self.result: tuple[str, Any] = ("error", DriverError("call never ran"))


class Channel:
    """One path of calls into the driver, on its own thread, each bounded by a timeout.

    While a call is unanswered, no further call is queued behind it: `call` answers at once
    with `busy`, so a stuck SDK costs one thread, not the control loop. Its late answer is
    kept (see `late_result`) so a slow reply is not lost. The thread is a daemon: a call that
    never returns must not keep the process from exiting.
    """

    def __init__(self, name: str):
        self.name = name
        self._queue: queue.SimpleQueue[_Call | None] = queue.SimpleQueue()
        self._pending: _Call | None = None
        self._lock = threading.Lock()
        self._closed = False
        threading.Thread(target=self._work, name=f"aloha-{name}", daemon=True).start()

    def call(self, timeout_s: float, fn, *args) -> tuple[str, Any]:
        """('ok', result) | ('timeout', None) | ('busy', None) | ('error', exception)."""
        with self._lock:
            if self._closed:
                return "error", DriverError(f"channel {self.name} is closed")
            if self._pending is not None and not self._pending.done.is_set():
                return "busy", None
            self._pending = c = _Call(fn, args)
        self._queue.put(c)
        if not c.done.wait(timeout_s):
            return "timeout", None  # stays pending: its late answer is kept
        with self._lock:
            if self._pending is c:
                self._pending = None
        return c.result

    def late_result(self) -> tuple[str, Any] | None:
        """The answer of a call that timed out and has finished since, once."""
        with self._lock:
            c = self._pending
            if c is None or not c.done.is_set():
                return None
            self._pending = None
        return c.result

    def close(self) -> None:
        """Stops the thread after its present call (a stuck one is left behind)."""
        with self._lock:
            self._closed = True
        self._queue.put(None)

    def _work(self) -> None:
        while (c := self._queue.get()) is not None:
            try:
                c.result = ("ok", c.fn(*c.args))
            except BaseException as e:  # the driver's own failure, reported by the caller
                c.result = ("error", e)
            c.done.set()
