"""The real ALOHA behind the Robot interface, down to the driver boundary (driver.py).

What this layer guarantees, whatever the driver does:
- no hardware configured, or a device that does not open: connect() raises one RobotError;
- every command is finite, inside the joint ranges and at most `max_step_slack` x vmax x
  the control period away from the previous one (a too-fast command is slowed, never sent);
- a driver that stops answering costs at most `reply_timeout_s` per call: read() returns the
  last joint reading and the last valid frames (their stamps age), and link() reports the
  link lost after `link_timeout_s` without a reply, or without a write that went through;
- a reading or frame that is junk or stamped in the future is dropped, never passed on;
- a call that never returns does not keep the process from exiting (daemon threads).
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
    LeaderArms,
    load_driver,
)
from robots.aloha.errors import RobotError
from robots.aloha.interface import CameraFrame, LinkHealth, Observation

# A stamp later than now() by more than this is a broken clock (safety/health.py uses the same):
# trusting it would make every later, honest reading look old.
FUTURE_TOLERANCE_S = 0.05

NO_HARDWARE = (
    "aloha_real: no hardware configured: set real.driver and real.device in "
    "configs/robots/aloha_real.yaml (see robots/aloha/README.md, 'Real hardware')"
)


class RealBackend:
    twin = None  # hardware: no simulation to step, no ground truth, no scorer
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
        self._leaders = Channel("leaders")  # the leaders' buses are not the followers'
        self.leader_error = ""
        self._opened = False
        self._driver_open = False
        self._closed = False
        self._last: JointReading | None = None
        self._last_reply = float("-inf")
        self._last_cmd: np.ndarray | None = None  # stack units
        self._last_cmd_t = float("-inf")
        # A write that timed out may still reach the robot: until one is confirmed, the next
        # command stays within a step of both, whichever the servos got.
        self._unconfirmed: np.ndarray | None = None
        self._write_failing_since: float | None = None  # first failed write since one went
        self._write_error = ""
        self._frames = {c: CameraFrame(None, float("nan")) for c in self.cameras}  # last valid
        self.missed_replies = 0
        self.slowed_commands = 0
        self.invalid_readings = 0  # joint readings dropped: junk, NaN, stamped in the future
        self.invalid_frames = 0  # camera streams dropped: junk, wrong shape, bad stamp
        self.last_error = ""  # why the joint link last failed
        # the driver's own message for the last call that failed since a reply came: a
        # timeout or a busy channel after it keeps it, so the event says what happened
        self.driver_error = ""
        self.last_camera_error = ""  # why a camera last failed (the link does not depend on it)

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
            timeout = self.real.reply_timeout_s * 4
            status, out = self._joints.call(timeout, self._driver.close)
            if status == "busy":  # the bus is stuck in an earlier call: still try torque-off
                closer = Channel("close")
                status, out = closer.call(timeout, self._driver.close)
                closer.close()
            if status != "ok":
                self._miss(status, out)
            self._driver_open = False
        self._opened = False
        for ch in (self._joints, self._leaders, *self._cams.values()):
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
        """The newest valid frame of each stream, with its own capture stamp. A missing or
        invalid one repeats the last valid frame, stamp unchanged: its age is for the
        stack's staleness monitor to judge, not a one-step hole. Never raises."""
        ch = self._cams[name]
        late = ch.late_result()  # a slow reply is still a frame, judged by its stamp
        if late is not None:
            self._take_frame(name, *late)
        self._take_frame(
            name, *ch.call(self.real.reply_timeout_s, self._driver.read_camera, name)
        )
        kept = self._frames[name]
        return CameraFrame(kept.rgb, kept.rgb_stamp, kept.depth, kept.depth_stamp)

    def _take_frame(self, name: str, status: str, out) -> None:
        if status in ("busy", "timeout") or (status == "ok" and out is None):
            return  # no frame this time (None: the driver has nothing new)
        if status == "error":
            self.last_camera_error = f"{name}: {_one_line(out)}"
            return
        if not isinstance(out, CameraReading):
            self.invalid_frames += 1
            self.last_camera_error = f"{name}: driver returned {type(out).__name__}"
            return
        rgb, why = _valid_rgb(out.rgb)
        self._keep(name, "rgb", out.rgb, rgb, why, out.rgb_stamp)
        kept = self._frames[name].rgb  # depth must match the rgb it is returned with
        depth, why = _valid_depth(out.depth, None if kept is None else kept.shape[:2])
        self._keep(name, "depth", out.depth, depth, why, out.depth_stamp)

    def _keep(self, name: str, stream: str, raw, image, why: str, stamp) -> None:
        """Keep `image` (validated `raw`) as the stream's frame, unless it or its stamp is bad."""
        if raw is None:
            return  # nothing new on this stream
        t = _valid_stamp(stamp, self.now())
        if image is not None and t is None:
            why = f"stamp {stamp!r} is missing or in the future"
        if image is None or t is None:
            self.invalid_frames += 1
            self.last_camera_error = f"{name} {stream}: {why}"
            return
        kept = self._frames[name]
        # An older frame than the kept one is a late one: it changes nothing.
        if not t < getattr(kept, f"{stream}_stamp"):
            setattr(kept, stream, image)
            setattr(kept, f"{stream}_stamp", t)

    def link(self) -> LinkHealth:
        now, limit = self.now(), self.real.link_timeout_s
        age = now - self._last_reply
        if not self._opened:
            return LinkHealth(False, age, "closed" if self._closed else "not connected")
        if age > limit:
            return LinkHealth(
                False,
                age,
                f"no reply for {age:.3f} s (limit {limit:g} s)"
                + (f": {self.last_error}" if self.last_error else ""),
            )
        # Reads that answer do not make a robot that takes no commands a working link.
        if self._write_failing_since is not None:
            failing = now - self._write_failing_since
            if failing > limit:
                return LinkHealth(
                    False,
                    max(age, failing),
                    f"no command went through for {failing:.3f} s (limit {limit:g} s): "
                    f"{self._write_error}",
                )
        return LinkHealth(True, age, "")

    def now(self) -> float:
        return float(self._clock())

    def leaders(self) -> np.ndarray | None:
        """The leader arms' 14 joints in stack units (teleoperation's input), or None: no
        leaders on this driver, or no valid answer within reply_timeout_s (why: in
        `leader_error`). Never raises for the hardware, never hangs."""
        self._require_open()
        if not isinstance(self._driver, LeaderArms):
            self.leader_error = "the driver reads no leader arms"
            return None
        status, out = self._leaders.call(self.real.reply_timeout_s, self._driver.read_leaders)
        why = _joint_problem(out, self.now()) if status == "ok" else status
        if why:
            self.leader_error = _one_line(out) if status == "error" else why
            return None
        q = self.description.from_native(np.asarray(out.positions, np.float64), self.gripper)
        gi = list(GRIPPER_INDEX)
        q[gi] = np.clip(q[gi], 0.0, 1.0)
        return np.clip(q, self.description.lo, self.description.hi)

    # ---- acting ---------------------------------------------------------------------------

    def command(self, q: np.ndarray) -> None:
        """Send 14 joint targets (stack units): clipped to the ranges and slew-limited."""
        self._require_open()
        q = check_command(q)
        d = self.description
        self._write(np.clip(q, d.lo, d.hi))

    def hold(self) -> None:
        """Arms hold the measured position, grippers keep their last target (a grasp keeps
        squeezing). Slew-limited like command(): a spiked or stale reading is not where the
        robot is, and must not become one fast jump."""
        self._require_open()
        q = self._measured()
        if self._last_cmd is not None:
            gi = list(GRIPPER_INDEX)
            q[gi] = self._last_cmd[gi]
        self._write(np.clip(q, self.description.lo, self.description.hi))

    def _write(self, q: np.ndarray) -> None:
        """Send q (in range, stack units), at most one step from the last command sent."""
        t = self.now()
        prev = self._last_cmd if self._last_cmd is not None else self._measured()
        # A late step may move further, up to 2 periods' worth (a long gap restarts from here).
        elapsed = min(max(t - self._last_cmd_t, self.period), 2 * self.period)
        step = self.real.max_step_slack * self.description.vmax * elapsed
        lo, hi = prev - step, prev + step
        if self._unconfirmed is not None:
            lo = np.maximum(lo, self._unconfirmed - step)
            hi = np.minimum(hi, self._unconfirmed + step)
        limited = np.clip(q, lo, hi)
        if np.any(limited != q):
            self.slowed_commands += 1
        q_hw = self.description.to_native(limited, self.gripper)
        status, out = self._joints.call(self.real.reply_timeout_s, self._driver.write_joints, q_hw)
        if status == "ok":
            self._last_reply = self.now()
            self._last_cmd, self._last_cmd_t = limited, t
            self._write_failing_since, self._unconfirmed = None, None
        else:
            if status == "timeout":
                self._unconfirmed = limited
            self._miss(status, out)
            if status != "busy":  # busy: stuck in a read, which the reply age already reports
                self._write_error = f"write_joints: {self.last_error}"
                if self._write_failing_since is None:
                    self._write_failing_since = t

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
        self.driver_error = ""

    def _valid_reading(self, out) -> JointReading | None:
        """`out` as a clean JointReading, or None (with the reason in last_error): a dropped
        reading is no reply, so a driver that keeps sending junk loses the link."""
        why = _joint_problem(out, self.now())
        if why:
            self.invalid_readings += 1
            self.last_error = why
            return None
        if self._last is not None and out.stamp <= self._last.stamp:
            return None  # not newer than what we have: keep the present one
        return JointReading(
            np.asarray(out.positions, dtype=np.float64),
            np.asarray(out.velocities, dtype=np.float64),
            float(out.stamp),
        )

    def _miss(self, status: str, out) -> None:
        self.missed_replies += 1
        if status == "error":
            self.last_error = self.driver_error = _one_line(out)
            return
        if status == "timeout":
            why = f"driver call timed out after {self.real.reply_timeout_s:g} s"
        else:
            why = "driver still busy with an unanswered call"
        self.last_error = why + (f" (after: {self.driver_error})" if self.driver_error else "")


def _joint_problem(out, now: float) -> str:
    """Why `out` is not a usable joint reading ("" if it is)."""
    if not isinstance(out, JointReading):
        return f"driver returned {type(out).__name__}, not a JointReading"
    try:
        pos = np.asarray(out.positions, dtype=np.float64)
        vel = np.asarray(out.velocities, dtype=np.float64)
        stamp = float(out.stamp)
    except (TypeError, ValueError) as e:
        return f"driver reading is not numeric: {_one_line(e)}"
    if pos.shape != (14,) or vel.shape != (14,):
        return f"driver reading has shape {pos.shape}/{vel.shape}, expected 14 joints"
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.isfinite(stamp)):
        return "driver reading holds NaN or Inf"
    if stamp > now + FUTURE_TOLERANCE_S:
        return (
            f"driver reading stamped {stamp - now:.3f} s in the future: its clock is not "
            "time.monotonic()"
        )
    return ""


def _valid_stamp(stamp, now: float) -> float | None:
    try:
        stamp = float(stamp)
    except (TypeError, ValueError):
        return None
    return stamp if np.isfinite(stamp) and stamp <= now + FUTURE_TOLERANCE_S else None


def _valid_rgb(rgb) -> tuple[np.ndarray | None, str]:
    """`rgb` and "" if it is uint8 H x W x 3 with H, W >= 1, else None and why not."""
    ok = (
        isinstance(rgb, np.ndarray)
        and rgb.dtype == np.uint8
        and rgb.ndim == 3
        and rgb.shape[2] == 3
        and min(rgb.shape[:2]) >= 1
    )
    return (rgb, "") if ok else (None, f"{_kind(rgb)} is not uint8 H x W x 3")


def _valid_depth(depth, shape) -> tuple[np.ndarray | None, str]:
    """Depth as float32 metres and "", or None and why not. `shape`: the rgb's H x W."""
    if not (isinstance(depth, np.ndarray) and depth.ndim == 2 and depth.size > 0):
        return None, f"{_kind(depth)} is not a non-empty H x W array"
    if shape is not None and depth.shape != shape:
        return None, f"shape {depth.shape} differs from the rgb's {shape}"
    if not (np.issubdtype(depth.dtype, np.integer) or np.issubdtype(depth.dtype, np.floating)):
        return None, f"dtype {depth.dtype} is not numeric"
    try:
        return depth.astype(np.float32, copy=False), ""
    except (TypeError, ValueError) as e:
        return None, _one_line(e)


def _kind(x) -> str:
    if isinstance(x, np.ndarray):
        return f"{x.dtype} array {x.shape}"
    return type(x).__name__


def _one_line(e) -> str:
    text = str(e).strip().splitlines()
    name = (
        type(e).__name__ if isinstance(e, BaseException) and not isinstance(e, DriverError) else ""
    )
    msg = text[0] if text else repr(e)
    return f"{name}: {msg}" if name else msg
