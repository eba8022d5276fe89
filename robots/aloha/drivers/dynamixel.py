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
from robots.aloha.drivers.camera import Camera, OpenCVCamera
from robots.aloha.drivers.depth_camera import RealSenseCamera, StreamDepthCamera
from robots.aloha.drivers.layout import load_layouts

RANGE_MARGIN = 0.05  # rad: a joint resting on its stop may read a hair past its range


class DynamixelAloha:
    def __init__(self, device: str, right: str, leader_left: str = "", leader_right: str = "",
                 baud: int | None = None, calibration: str = "", servo_file: str = "",
                 watchdog_ms: float = 100.0, gripper_current_limit: int = 300,
                 health_every: int = 10, latency_ms: float = 16.0,
                 cameras: dict[str, str | int] | None = None,
                 depth_cameras: dict[str, str] | None = None,
                 camera_size: list[int] | None = None, camera_open_s: float = 5.0):
        """`cameras`: {name: V4L2 index or path, URL, file, or realsense:SERIAL};
        `depth_cameras`: {name: a 16-bit depth stream (URL, file) or realsense:SERIAL},
        aligned to that name's colour camera (one RealSense serves both)."""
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
        size = tuple(camera_size) if camera_size else None
        self.cameras, self.depth_cameras = _cameras(cameras or {}, depth_cameras or {}, size)
        self.camera_open_s = camera_open_s
        self.health_every = max(1, int(health_every))
        self._steps = 0
        self._reopened = 0

    # ---- the Driver boundary ----------------------------------------------------------------

    def open(self) -> None:
        for cam in self._all_cameras():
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
        for kind, cams in (("camera", self.cameras), ("depth camera", self.depth_cameras)):
            for name, cam in cams.items():
                while cam.read() is None:
                    if time.monotonic() > deadline:
                        raise DriverError(
                            f"{kind} {name} gave no frame within {self.camera_open_s:g} s "
                            f"({cam.last_error or 'nothing yet'}): check its cable and source")
                    time.sleep(0.01)

    def read_camera(self, name: str) -> CameraReading | None:
        cam, depth_cam = self.cameras.get(name), self.depth_cameras.get(name)
        colour = cam.read() if cam is not None else None
        if depth_cam is None or depth_cam is cam:
            return colour
        depth = depth_cam.read()
        if depth is None:
            return colour
        if colour is None:
            return CameraReading(None, float("nan"), depth.depth, depth.depth_stamp)
        return CameraReading(colour.rgb, colour.rgb_stamp, depth.depth, depth.depth_stamp)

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
        for cam in self._all_cameras():
            cam.stop()

    def _all_cameras(self) -> list[Camera]:
        out = list(self.cameras.values())
        return out + [c for c in self.depth_cameras.values() if c not in out]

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


REALSENSE = "realsense:"


def _cameras(colour: dict, depth: dict, size: tuple[int, int] | None
             ) -> tuple[dict[str, Camera], dict[str, Camera]]:
    """The colour and depth cameras by name; a RealSense named for both is one device."""
    unknown = set(depth) - set(colour)
    if unknown:
        raise DriverError(f"depth_cameras {sorted(unknown)} have no colour camera of that "
                          "name: depth is aligned to a colour camera")
    realsense: dict[str, RealSenseCamera] = {}

    def open_one(src, kind: str) -> Camera:
        if str(src).startswith(REALSENSE):
            serial = str(src)[len(REALSENSE):]
            if serial not in realsense:
                realsense[serial] = RealSenseCamera(serial, size=size)
            return realsense[serial]
        if kind == "depth":
            return StreamDepthCamera(str(src), size=size)
        return OpenCVCamera(src, size=size)

    cams = {name: open_one(src, "colour") for name, src in colour.items()}
    return cams, {name: open_one(src, "depth") for name, src in depth.items()}
