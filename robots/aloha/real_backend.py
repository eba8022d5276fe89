"""The real ALOHA behind the Robot interface, down to the driver boundary (driver.py).

What this layer guarantees, whatever the driver does:
- no hardware configured, or a device that does not open: connect() raises one RobotError;
- every command is finite, inside the joint ranges and at most `max_step_slack` x vmax x
  the control period away from the previous one (a too-fast command is slowed, never sent);
- a driver that stops answering costs at most `reply_timeout_s` per call: read() returns the
  last joint reading (its stamp ages) and no new frames, and link() reports the link lost
  after `link_timeout_s` without a reply.
Units: the driver's are hardware units (gripper per `grippers.real` in the description or
`real.gripper` in the config); everything above this file is in stack units.
"""

from __future__ import annotations

import time

import numpy as np

from robots.aloha.config import RobotConfig
from robots.aloha.description import (
    GRIPPER_INDEX,
    AlohaDescription,
    GripperMap,
    check_command,
    load_description,
)
from robots.aloha.driver import (
    CameraReading,
    Channel,
    Driver,
    DriverError,
    JointReading,
    load_driver,
)
from robots.aloha.errors import RobotError
from robots.aloha.interface import CameraFrame, LinkHealth, Observation

NO_HARDWARE = (
    "aloha_real: no hardware configured: set real.driver and real.device in "
    "configs/robots/aloha_real.yaml (see robots/aloha/README.md, 'Real hardware')"
)


class RealBackend:
    def __init__(
        self,
        cfg: RobotConfig,
        description: AlohaDescription | None = None,
        driver: Driver | None = None,
        clock=time.monotonic,
    ):
        self.cfg = cfg
        self.real = cfg.real
        self.description = description or load_description(cfg.description or None)
        self.cameras = tuple(cfg.cameras)
        self.period = 1.0 / cfg.control_hz
        g = self.real.gripper
        self.gripper = (
            GripperMap("real", self.description.gripper("real").unit, g.closed, g.open)
            if g is not None
            else self.description.gripper("real")
        )
        self._driver = driver
        self._clock = clock
        self._joints = Channel("joints")  # reads and writes share one bus: one thread
        self._cams = {c: Channel(c) for c in self.cameras}
        self._opened = False
        self._driver_open = False
        self._closed = False
        self._last: JointReading | None = None
        self._last_reply = float("-inf")
        self._last_cmd: np.ndarray | None = None  # stack units
        self._last_cmd_t = float("-inf")
        self.missed_replies = 0
        self.slowed_commands = 0
        self.last_error = ""

    # ---- life cycle -----------------------------------------------------------------------

    def connect(self) -> None:
        if self._opened:
            return
        if self._closed:
            raise RobotError("aloha_real: this backend was closed: make a new one to reconnect")
        if self._driver is None:
            if not self.real.driver or not self.real.device:
                raise RobotError(NO_HARDWARE)
            try:
                self._driver = load_driver(
                    self.real.driver, self.real.device, self.real.driver_args
                )
            except ValueError as e:
                raise RobotError(f"aloha_real: {e}") from None
            except Exception as e:  # the SDK's own constructor failed
                raise RobotError(
                    f"aloha_real: driver {self.real.driver} failed to start: {_one_line(e)}"
                ) from None
        where = self.real.device or "the device"
        status, out = self._joints.call(self.real.open_timeout_s, self._driver.open)
        if status == "timeout":
            raise RobotError(
                f"aloha_real: {where} did not open within {self.real.open_timeout_s:g} s: "
                "check power, cable and permissions"
            )
        if status == "error":
            raise RobotError(f"aloha_real: cannot open {where}: {_one_line(out)}")
        self._driver_open = True  # from here on close() must close it
        status, out = self._joints.call(self.real.open_timeout_s, self._driver.read_joints)
        reading = self._valid_reading(out) if status == "ok" else None
        if reading is None:
            raise RobotError(
                f"aloha_real: {where} opened but gives no joint reading "
                f"({self.last_error or status}): check that every servo answers"
            )
        self._accept(reading)
        self._opened = True

    def close(self) -> None:
        """Idempotent; a driver that does not close in time is left behind, not waited on."""
        if self._closed:
            return
        self._closed = True
        if self._driver_open:
            self._joints.call(self.real.reply_timeout_s * 4, self._driver.close)
            self._driver_open = False
        self._opened = False
        for ch in (self._joints, *self._cams.values()):
            ch.close()

    # ---- sensing --------------------------------------------------------------------------

    def read(self) -> Observation:
        self._require_open()
        late = self._joints.late_result()
        if late is not None and late[0] == "ok" and isinstance(late[1], JointReading):
            reading = self._valid_reading(late[1])
            if reading is not None:
                self._accept(reading)
        status, out = self._joints.call(self.real.reply_timeout_s, self._driver.read_joints)
        if status == "ok":
            reading = self._valid_reading(out)
            if reading is not None:
                self._accept(reading)
        else:
            self._miss(status, out)
        d, last = self.description, self._last
        return Observation(
            stamp=last.stamp,
            qpos=self._measured(),
            qvel=d.velocity_from_native(last.velocities, self.gripper),
            cams={c: self._read_camera(c) for c in self.cameras},
        )

    def _read_camera(self, name: str) -> CameraFrame:
        ch = self._cams[name]
        ch.late_result()  # a late frame is stale by now: drop it
        status, out = ch.call(self.real.reply_timeout_s, self._driver.read_camera, name)
        if status != "ok" or not isinstance(out, CameraReading):
            return CameraFrame(None, float("nan"))
        rgb, depth = out.rgb, out.depth
        if not (isinstance(rgb, np.ndarray) and rgb.ndim == 3 and rgb.dtype == np.uint8):
            rgb = None  # not an image: a dropout for the health monitors, not a crash
        if not (isinstance(depth, np.ndarray) and depth.ndim == 2):
            depth = None
        return CameraFrame(
            rgb,
            out.rgb_stamp if rgb is not None else float("nan"),
            None if depth is None else depth.astype(np.float32, copy=False),
            out.depth_stamp if depth is not None else float("nan"),
        )

    def link(self) -> LinkHealth:
        age = self.now() - self._last_reply
        if not self._opened:
            return LinkHealth(False, age, "closed" if self._closed else "not connected")
        if age > self.real.link_timeout_s:
            return LinkHealth(
                False,
                age,
                f"no reply for {age:.3f} s (limit {self.real.link_timeout_s:g} s)"
                + (f": {self.last_error}" if self.last_error else ""),
            )
        return LinkHealth(True, age, "")

    def now(self) -> float:
        return float(self._clock())

    # ---- acting ---------------------------------------------------------------------------

    def command(self, q: np.ndarray) -> None:
        """Send 14 joint targets (stack units): clipped to the ranges and slew-limited."""
        self._require_open()
        q = check_command(q)
        d = self.description
        q = np.clip(q, d.lo, d.hi)
        t = self.now()
        prev = self._last_cmd if self._last_cmd is not None else self._measured()
        # A late step may move further, up to 2 periods' worth (a long gap restarts from here).
        elapsed = min(max(t - self._last_cmd_t, self.period), 2 * self.period)
        step = self.real.max_step_slack * d.vmax * elapsed
        limited = np.clip(q, prev - step, prev + step)
        if np.any(limited != q):
            self.slowed_commands += 1
        self._write(limited, t)

    def hold(self) -> None:
        """Arms hold the measured position (the robot is there: no slew limit needed);
        grippers keep their last target, so a grasp keeps squeezing."""
        self._require_open()
        q = self._measured()
        if self._last_cmd is not None:
            gi = list(GRIPPER_INDEX)
            q[gi] = self._last_cmd[gi]
        self._write(np.clip(q, self.description.lo, self.description.hi), self.now())

    def _write(self, q: np.ndarray, t: float) -> None:
        q_hw = self.description.to_native(q, self.gripper)
        status, out = self._joints.call(self.real.reply_timeout_s, self._driver.write_joints, q_hw)
        if status == "ok":
            self._last_reply = self.now()
            self._last_cmd, self._last_cmd_t = q, t
        else:
            self._miss(status, out)

    # ---- models for the stack ---------------------------------------------------------------

    def scripted_policy(self):
        raise RobotError(
            "aloha_real: the scripted policy is the twin's expert (it reads the twin's ground "
            "truth) and cannot drive a real robot: pass --policy with a checkpoint, a policy "
            "config or zenoh:ENDPOINT"
        )

    def kinematics_model(self):
        """The arms' MuJoCo model (the twin's, with this description's ranges; check.py keeps
        it equal to the URDF) for the executor's IK and collision limits."""
        from robots.aloha.twin_backend import kinematics_model

        return kinematics_model(self.description)

    # ---- internals --------------------------------------------------------------------------

    def _require_open(self) -> None:
        if not self._opened:
            raise RobotError("aloha_real: not connected: call connect() first")

    def _measured(self) -> np.ndarray:
        """The last joint reading in stack units; grippers clipped to [0, 1] (a calibration
        a hair off must not read as beyond open or closed)."""
        q = self.description.from_native(self._last.positions, self.gripper)
        gi = list(GRIPPER_INDEX)
        q[gi] = np.clip(q[gi], 0.0, 1.0)
        return q

    def _accept(self, reading: JointReading) -> None:
        self._last = reading
        self._last_reply = self.now()

    def _valid_reading(self, out) -> JointReading | None:
        if not isinstance(out, JointReading):
            self.last_error = f"driver returned {type(out).__name__}, not a JointReading"
            return None
        pos = np.asarray(out.positions, dtype=np.float64)
        vel = np.asarray(out.velocities, dtype=np.float64)
        if pos.shape != (14,) or vel.shape != (14,) or not np.isfinite(out.stamp):
            self.last_error = (
                f"driver reading has shape {pos.shape}/{vel.shape}, expected 14 joints"
            )
            return None
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            self.last_error = "driver reading holds NaN or Inf"
            return None
        if self._last is not None and out.stamp <= self._last.stamp:
            return None  # not newer than what we have: keep the present one
        return JointReading(pos, vel, float(out.stamp))

    def _miss(self, status: str, out) -> None:
        self.missed_replies += 1
        if status == "error":
            self.last_error = _one_line(out)
        elif status == "timeout":
            self.last_error = f"driver call timed out after {self.real.reply_timeout_s:g} s"
        else:
            self.last_error = "driver still busy with an unanswered call"


def _one_line(e) -> str:
    text = str(e).strip().splitlines()
    name = (
        type(e).__name__ if isinstance(e, BaseException) and not isinstance(e, DriverError) else ""
    )
    msg = text[0] if text else repr(e)
    return f"{name}: {msg}" if name else msg
