"""The real ALOHA's joints on Dynamixel buses (dynamixel-sdk): a Driver (robots/aloha/driver.py).

One bus per arm (a U2D2, 1 Mbps, Protocol 2.0): `device` is the left follower's port,
`right` the right follower's; `leader_left` / `leader_right` (optional) the leaders', read by
teleoperation. Each control step is one Sync Read per follower bus (present current,
velocity and position of every servo) and one Sync Write of goal positions. Every
`health_every` steps a Sync Read of hardware error status through bus watchdog finds a
servo in hardware error (rebooted) or stopped by its watchdog (re-armed); that step's
call raises a DriverError saying so, so the stack records it and its safety layer acts.

Install: pip install -e ".[real]". Configure: robots/aloha/README.md, "The real ALOHA".
"""

from __future__ import annotations

import time

import numpy as np

from robots.aloha.description import JOINT_NAMES, load_description
from robots.aloha.driver import CameraReading, DriverError, JointReading
from robots.aloha.drivers.arm import Arm, ArmSettings
from robots.aloha.drivers.bus import Bus
from robots.aloha.drivers.calibration import load_calibration
from robots.aloha.drivers.camera import OpenCVCamera
from robots.aloha.drivers.layout import load_layouts

RANGE_MARGIN = 0.05  # rad: a joint resting on its stop may read a hair past its range


class DynamixelAloha:
    def __init__(self, device: str, right: str, leader_left: str = "", leader_right: str = "",
                 baud: int | None = None, calibration: str = "", servo_file: str = "",
                 watchdog_ms: float = 100.0, gripper_current_limit: int = 300,
                 health_every: int = 10, latency_ms: float = 16.0,
                 cameras: dict[str, str | int] | None = None,
                 camera_size: list[int] | None = None, camera_open_s: float = 5.0):
        if not device or not right:
            raise DriverError("DynamixelAloha needs device (left follower port) and right")
        file_baud, layouts = load_layouts(servo_file or None)
        cal = load_calibration(calibration or None)
        self.description = load_description()
        gripper = self.description.gripper("real")
        settings = ArmSettings(watchdog_s=watchdog_ms / 1000.0,
                               gripper_current_limit=int(gripper_current_limit))
        baud = int(baud or file_baud)
        ports = {"follower_left": device, "follower_right": right,
                 "leader_left": leader_left, "leader_right": leader_right}
        self.arms: dict[str, Arm] = {}
        for name, port in ports.items():
            if port:
                kind = "vx300s" if name.startswith("follower") else "wx250s"
                bus = Bus(name, port, baud, latency_ms)
                self.arms[name] = Arm(name, bus, layouts[kind], cal[name], gripper, settings,
                                      driven=name.startswith("follower"))
        self.followers = [self.arms["follower_left"], self.arms["follower_right"]]
        self.leaders = [a for n, a in self.arms.items() if n.startswith("leader")]
        self.cameras = {name: OpenCVCamera(src, size=tuple(camera_size) if camera_size else None)
                        for name, src in (cameras or {}).items()}
        self.camera_open_s = camera_open_s
        self.health_every = max(1, int(health_every))
        self._steps = 0
        self._reopened = 0

    # ---- the Driver boundary ----------------------------------------------------------------

    def open(self) -> None:
        for cam in self.cameras.values():
            cam.start()
        try:
            for arm in self.arms.values():
                arm.open()
            self._wait_for_frames()
        except DriverError:
            self._stop_cameras()  # the backend does not close what did not open
            raise
        self._check_ranges(self._read(self.followers).positions, "follower")
        if len(self.leaders) == 2:
            self._check_ranges(self._read(self.leaders).positions, "leader")

    def _check_ranges(self, q: np.ndarray, role: str) -> None:
        """A joint read outside the description's range: the calibration is wrong (or the
        arm is not assembled as the servo file says). Refused before anything moves."""
        d = self.description
        lo = d.to_native(d.lo, "real") - RANGE_MARGIN
        hi = d.to_native(d.hi, "real") + RANGE_MARGIN
        bad = np.flatnonzero((q < lo) | (q > hi))
        if bad.size:
            k = int(bad[0])
            raise DriverError(f"{role} {JOINT_NAMES[k]} reads {q[k]:.3f} rad, outside its "
                              f"range {lo[k] + RANGE_MARGIN:.3f}..{hi[k] - RANGE_MARGIN:.3f}: "
                              "calibrate the robot (`stack calibrate`)")

    def read_joints(self) -> JointReading:
        self._steps += 1
        reading = self._read(self.followers)  # may reopen a port that had failed
        reopened = sum(a.bus.reopened for a in self.followers)
        if self._steps % self.health_every == 0 or reopened != self._reopened:
            self._reopened = reopened  # after a replug the watchdogs have surely fired
            for arm in self.followers:
                arm.check_health()
        return reading

    def read_leaders(self) -> JointReading:
        """The leaders' joints (real units, as the followers'): teleoperation's input."""
        if len(self.leaders) != 2:
            raise DriverError("no leader arms configured: set leader_left and leader_right")
        return self._read(self.leaders)

    def _wait_for_frames(self) -> None:
        deadline = time.monotonic() + self.camera_open_s
        for name, cam in self.cameras.items():
            while cam.latest() is None:
                if time.monotonic() > deadline:
                    raise DriverError(f"camera {name} ({cam.source}) gave no frame within "
                                      f"{self.camera_open_s:g} s: check its cable and source")
                time.sleep(0.01)

    def read_camera(self, name: str) -> CameraReading | None:
        cam = self.cameras.get(name)
        got = cam.latest() if cam is not None else None
        return None if got is None else CameraReading(got[0], got[1])

    def write_joints(self, q: np.ndarray) -> None:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (14,) or not np.all(np.isfinite(q)):
            raise DriverError("write_joints takes 14 finite joint values: nothing was sent")
        errors = []
        for k, arm in enumerate(self.followers):  # one arm's failure must not starve the other
            try:
                arm.write(q[7 * k:7 * k + 7])
                if not arm.armed:
                    arm.arm_watchdog()
            except DriverError as e:
                errors.append(str(e))
        if errors:
            raise DriverError("; ".join(errors))

    def close(self) -> None:
        """Followers hold where they are (goal = present), torque left on: an arm that let
        go would fall. The bus watchdog keeps them stopped; power down at the supply."""
        for arm in self.followers:
            try:
                if arm.bus.is_open and arm.armed:  # never commanded: nothing is moving
                    q, _ = arm.read()
                    arm.write(q)
            except DriverError:
                pass
        for arm in self.arms.values():
            arm.bus.close()
        self._stop_cameras()

    def _stop_cameras(self) -> None:
        for cam in self.cameras.values():
            cam.stop()

    def torque_off(self) -> None:
        """Every arm limp, tip to base (support the arms first: they fall)."""
        for arm in self.arms.values():
            arm.torque(False)

    @property
    def events(self) -> list[str]:
        return [e for a in self.arms.values() for e in a.events]

    def _read(self, arms) -> JointReading:
        parts = [arm.read() for arm in arms]
        stamp = time.monotonic()
        return JointReading(np.concatenate([p[0] for p in parts]),
                            np.concatenate([p[1] for p in parts]), stamp)
