"""The emulated ALOHA: four buses of emulated servos on pseudo-terminals, a physics behind
the followers, and leaders that move as a teleoperator's hands would.

Followers (vx300s): each joint's servos take goal positions from the wire; a physics loop
drives the joint toward the master's goal while its torque is on (NaN otherwise: it stays)
and writes present position, velocity and current back into master and shadow. Leaders
(wx250s) report a scripted motion (e.g. the twin's expert) and are never driven.
The loop also runs every servo's Bus Watchdog, so a stack that dies stops the arms.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from robots.aloha.description import JOINTS, SIDES
from robots.aloha.drivers.control_table import HW_OVERLOAD, RAD_PER_TICK
from robots.aloha.drivers.layout import ArmLayout, load_layouts
from robots.aloha.emulator.cameras import Cameras, MjpegServer
from robots.aloha.emulator.depth_stream import DepthServer
from robots.aloha.emulator.faults import FaultPlan, parse_fault
from robots.aloha.emulator.physics import Physics
from robots.aloha.emulator.servo import Servo
from robots.aloha.emulator.wire import PtyBus

# ALOHA's udev names for its four U2D2 adapters
PORT_NAMES = {
    "follower_left": "ttyDXL_puppet_left",
    "follower_right": "ttyDXL_puppet_right",
    "leader_left": "ttyDXL_master_left",
    "leader_right": "ttyDXL_master_right",
}
FIGHT_S = 0.3
# A late loop steps the physics for the periods it missed, up to this many per loop: the
# world keeps the wall clock's time; beyond it the time is given up (`lost_s`), so that a
# starved emulator slows down rather than spirals.
MAX_CATCH_UP = 3
DRIVER = "robots.aloha.drivers.dynamixel:DynamixelAloha"


@dataclass
class Event:
    t: float  # monotonic seconds
    bus: str
    text: str


class EmulatedAloha:
    def __init__(self, folder: Path | str, physics: Physics,
                 leaders: Callable[[float], np.ndarray] | None = None,
                 mount_offsets: float = 0.0, seed: int = 0, servo_file: str | None = None,
                 faults: list[str] = (), cameras: Cameras | None = None,
                 camera_hz: float = 10.0):
        """`leaders(t)` gives the leaders' 14 joints (real units) at monotonic time t;
        `mount_offsets` (rad) spreads each servo's horn angle at random (seeded), as assembly
        does, so that an uncalibrated arm reads off; `faults` are wire-fault specs
        (faults.py); `cameras` draws the cameras' frames, every 1/camera_hz s of the wall
        clock, only those of cameras a client has open."""
        self.folder = Path(folder)
        self.physics, self.leaders = physics, leaders
        self.baud, layouts = load_layouts(servo_file)
        self.servo_file = servo_file
        rng = np.random.default_rng(seed)
        self.layouts: dict[str, ArmLayout] = {}
        self.buses: dict[str, PtyBus] = {}
        for k, (name, port) in enumerate(PORT_NAMES.items()):
            layout = layouts["vx300s" if name.startswith("follower") else "wx250s"]
            servos = _servos(layout, rng, mount_offsets)
            self.layouts[name] = layout
            self.buses[name] = PtyBus(name, self.folder / port, servos, seed=seed + k)
        if not (math.isfinite(camera_hz) and camera_hz > 0):
            raise ValueError(f"camera_hz = {camera_hz!r}: give a positive frame rate")
        self.cameras = cameras
        self.camera_names = tuple(cameras.names) if cameras is not None else ()
        self.camera_hz = float(camera_hz)
        self.video = MjpegServer(self.camera_names) if self.camera_names else None
        self.depth = (DepthServer(self.camera_names, self.camera_hz)
                      if self.camera_names and cameras.depth else None)
        self.plan = FaultPlan([parse_fault(f, tuple(PORT_NAMES)) for f in faults], self.buses)
        self.events: list[Event] = []
        self.loops = 0  # physics steps taken
        self.lost_s = 0.0  # wall time the physics gave up when it could not keep up
        self._leader_packets = -1  # leader buses' packets when their pose was last computed
        self._stop = threading.Event()
        self._closed = self._started = False
        self._thread: threading.Thread | None = None
        self._watchdog_seen: set[tuple[str, int]] = set()
        self._fighting: dict[tuple[str, int], float] = {}  # (bus, shadow id) -> since

    # ---- life cycle ----------------------------------------------------------------------

    def start(self, loop: bool = True) -> EmulatedAloha:
        """Serve the buses (and cameras); run the physics loop on a thread of its own, or,
        with loop=False, leave it to the caller's `run()` (a MuJoCo renderer works only on
        the thread that made it)."""
        self._started = True
        self.folder.mkdir(parents=True, exist_ok=True)
        self._sense(time.monotonic())  # the servos read the physics' state from the start
        for bus in self.buses.values():
            bus.start()
        for server in (self.video, self.depth):
            if server is not None:
                server.start()
        if self.cameras is not None:
            self.cameras.start(self.publish)
        if loop:
            self._thread = threading.Thread(target=self.run, name="aloha-physics", daemon=True)
            self._thread.start()
        return self

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def request_stop(self) -> None:
        """Ends run() at its next step (safe from a signal handler); stop() cleans up."""
        self._stop.set()

    def stop(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.cameras is not None:
            self.cameras.stop()
        for bus in self.buses.values():
            bus.stop()
        for server in (self.video, self.depth):
            if server is not None:
                server.stop()

    def __enter__(self) -> EmulatedAloha:
        return self if self._started else self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def port(self, bus: str) -> str:
        return str(self.buses[bus].link)

    def servo(self, bus: str, joint: str, shadow: bool = False) -> Servo:
        j = self.layouts[bus].joints[JOINTS.index(joint)]
        return self.buses[bus].servos[j.shadow if shadow else j.id]

    def robot_config(self, calibration: str = "") -> dict:
        """A robot config (configs/robots/ form) that runs the stack on these buses."""
        args = {
            "right": self.port("follower_right"),
            "leader_left": self.port("leader_left"),
            "leader_right": self.port("leader_right"),
            "baud": self.baud,
            # the emulator shares this computer's cores with the stack: give a reply
            # 2 x 50 ms on the wire (the SDK's default assumes 2 x 16 ms)
            "latency_ms": 50.0,
        }
        if calibration:
            args["calibration"] = calibration
        if self.servo_file:
            args["servo_file"] = str(self.servo_file)
        if self.video is not None:
            args["cameras"] = {name: self.video.url(name) for name in self.camera_names}
        if self.depth is not None:
            args["depth_cameras"] = {name: self.depth.url(name) for name in self.camera_names}
        out = {
            "backend": "real",
            "control_hz": 50.0,
            "cameras": list(self.camera_names if self.video is not None else ()),
            "real": {"driver": DRIVER, "device": self.port("follower_left"),
                     "driver_args": args, "open_timeout_s": 10.0, "reply_timeout_s": 0.1},
        }
        if self.video is not None:  # the stack's staleness monitors expect this frame rate
            out["real"]["camera_hz"] = round(self.camera_hz, 3)
        return out

    def write_config(self, path: Path | str, calibration: str | None = None) -> Path:
        """The robot config at `path`; its calibration file beside it (`stack calibrate`)."""
        path = Path(path)
        if calibration is None:
            calibration = str(path.with_suffix(".calibration.yaml").resolve())
        path.write_text("# written by `stack emulate`: the emulated ALOHA's buses\n"
                        + yaml.safe_dump(self.robot_config(calibration), sort_keys=False))
        return path

    # ---- the loop --------------------------------------------------------------------------

    def run(self, duration: float | None = None) -> None:
        """The physics loop on the wall clock, until stop() (or `duration` seconds): step k
        of the physics is due at t0 + k * dt; a late loop takes the steps it owes (up to
        MAX_CATCH_UP). Frames are asked for at the cameras' rate and drawn elsewhere."""
        dt = self.physics.dt
        t0 = time.monotonic()
        end = math.inf if duration is None else t0 + duration
        t0 -= self.loops * dt  # a second run() goes on from the steps already taken
        frame_period, next_frame = 1.0 / self.camera_hz, time.monotonic()
        while not self._stop.is_set() and time.monotonic() < end:
            now = time.monotonic()
            self._run_faults(now)
            owed = int((now - t0) / dt) + 1 - self.loops
            if owed > MAX_CATCH_UP:  # too far behind: give that time up
                t0 += (owed - MAX_CATCH_UP) * dt
                self.lost_s += (owed - MAX_CATCH_UP) * dt
                owed = MAX_CATCH_UP
            if owed > 0:
                targets = self._targets(now)
                for _ in range(owed):
                    self.physics.step(targets)
                self.loops += owed
                self._sense(now)
            if self.cameras is not None and now >= next_frame:
                watched = self._watched()
                if watched:
                    self.cameras.capture(now, watched)
                next_frame = max(next_frame + frame_period, now)
            delay = t0 + self.loops * dt - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    def _watched(self) -> tuple[str, ...]:
        """The cameras some client has open (colour or depth): nobody's are not drawn."""
        return tuple(c for c in self.camera_names
                     if any(s is not None and s.watched(c) for s in (self.video, self.depth)))

    def publish(self, name: str, rgb: np.ndarray | None, depth: np.ndarray | None,
                stamp: float) -> None:
        """A camera's frame (rgb uint8, depth metres), from whatever thread draws them."""
        if rgb is not None and self.video is not None:
            self.video.publish(name, rgb)
        if depth is not None and self.depth is not None:
            self.depth.publish(name, depth)

    def _run_faults(self, now: float) -> None:
        first = self.first_command_at
        if first is not None and self.plan.faults:
            for line in self.plan.update(now - first):
                self.events.append(Event(now, "faults", line))

    @property
    def first_command_at(self) -> float | None:
        """When the stack first sent a follower goal positions: the fault plan's time zero."""
        times = [self.buses[f"follower_{s}"].stats.first_goal_at for s in SIDES]
        times = [t for t in times if t is not None]
        return min(times) if times else None

    def _targets(self, now: float) -> np.ndarray:
        """The followers' goals (real units), NaN where no servo drives the joint."""
        targets = np.full(14, np.nan)
        for s, side in enumerate(SIDES):
            bus = self.buses[f"follower_{side}"]
            with bus.lock:
                for servo in bus.servos.values():
                    servo.tick(now)
                self._note_watchdog(bus)
                for j, joint in enumerate(self.layouts[bus.name].joints):
                    goal = bus.servos[joint.id].goal_joint()
                    if goal is not None:
                        targets[7 * s + j] = goal
                    if joint.shadow:
                        self._fight(bus.name, bus.servos[joint.id], bus.servos[joint.shadow], now)
        return targets

    def _fight(self, bus: str, master: Servo, shadow: Servo, now: float) -> None:
        """Master and shadow driven to different angles strain each other: held for
        FIGHT_S, the shadow shuts down in overload, as a real pair would."""
        a, b = master.goal_joint(), shadow.goal_joint()
        key = (bus, shadow.id)
        if a is None or b is None or abs(a - b) < 0.05:
            self._fighting.pop(key, None)
            return
        since = self._fighting.setdefault(key, now)
        if now - since > FIGHT_S:
            shadow.fail(HW_OVERLOAD)
            self._fighting.pop(key, None)
            self.events.append(Event(now, bus, f"id {shadow.id} overload: fought its master "
                                                f"id {master.id} for {FIGHT_S:g} s"))

    def _sense(self, now: float) -> None:
        q, qd = self.physics.positions(), self.physics.velocities()
        for s, side in enumerate(SIDES):
            self._report(f"follower_{side}", q[7 * s:7 * s + 7], qd[7 * s:7 * s + 7])
        leaders = self._leader_pose(now)
        for s, side in enumerate(SIDES):
            if leaders is not None:
                self._report(f"leader_{side}", leaders[7 * s:7 * s + 7], np.zeros(7))
            self._tick_all(f"leader_{side}", now)

    def _leader_pose(self, now: float) -> np.ndarray | None:
        """The leaders' pose, new only when a controller has spoken to a leader bus since
        the last one (replaying the expert costs; a run without teleoperation reads none)."""
        if self.leaders is None:
            return None
        packets = sum(self.buses[f"leader_{side}"].stats.packets for side in SIDES)
        if packets == self._leader_packets:
            return None
        self._leader_packets = packets
        return np.asarray(self.leaders(now), dtype=np.float64)

    def _report(self, name: str, q: np.ndarray, qd: np.ndarray) -> None:
        bus = self.buses[name]
        with bus.lock:
            for j, joint in enumerate(self.layouts[name].joints):
                for sid in (joint.id, joint.shadow):
                    if sid is None:
                        continue
                    servo = bus.servos[sid]
                    goal = servo.goal_shaft()
                    shaft = servo.mount_sign * q[j] + servo.mount_offset
                    # current: a stiff servo pushing on its error, capped by its mode's limit
                    error = 0.0 if goal is None else goal - shaft
                    current = float(np.clip(error * 20.0, -3.0, 3.0))
                    cap = servo.goal_current_a()
                    if cap is not None:
                        current = float(np.clip(current, -cap, cap))
                    servo.set_present(shaft, servo.mount_sign * qd[j], current)

    def _tick_all(self, name: str, now: float) -> None:
        bus = self.buses[name]
        with bus.lock:
            for servo in bus.servos.values():
                servo.tick(now)
            self._note_watchdog(bus)

    def _note_watchdog(self, bus: PtyBus) -> None:
        """One event per bus whose watchdog stopped servos since the last look."""
        fired = [s for s in bus.servos.values() if s.watchdog_fired_at is not None]
        new = [s for s in fired if (bus.name, s.id) not in self._watchdog_seen]
        self._watchdog_seen -= {(bus.name, s.id) for s in bus.servos.values()
                                if s.watchdog_fired_at is None}
        if new:
            self._watchdog_seen |= {(bus.name, s.id) for s in new}
            names = {j.id: j.joint for j in self.layouts[bus.name].joints}
            what = ", ".join(names.get(s.id, f"id {s.id} (shadow)") for s in new)
            self.events.append(Event(min(s.watchdog_fired_at for s in new), bus.name,
                                     f"bus watchdog: stopped and holding: {what}"))

    # ---- status ----------------------------------------------------------------------------

    def timing(self) -> dict:
        """How the emulator kept time: physics steps taken, emulated seconds, wall seconds
        it gave up (behind by more than MAX_CATCH_UP steps), frames drawn and skipped."""
        out = {"physics_steps": self.loops, "sim_s": round(self.loops * self.physics.dt, 3),
               "lost_s": round(self.lost_s, 3)}
        if self.cameras is not None:
            out["frames"] = self.cameras.stats
        return out

    def status(self) -> dict:
        """Per bus: plugged, packets, and per joint torque, position (rad), hardware error."""
        out = {}
        for name, bus in self.buses.items():
            with bus.lock:
                joints = {}
                for joint in self.layouts[name].joints:
                    s = bus.servos[joint.id]
                    joints[joint.joint] = {
                        "torque": s.torque,
                        "rad": round(s.get_present_rad(), 4),
                        "hardware_error": s.hardware_error,
                        "watchdog": s.watchdog_fired_at is not None,
                    }
            out[name] = {"plugged": bus.plugged, "packets": bus.stats.packets,
                         "dropped": bus.stats.dropped, "corrupted": bus.stats.corrupted,
                         "joints": joints}
        return out


def _servos(layout: ArmLayout, rng: np.random.Generator, spread: float) -> list[Servo]:
    out = []
    for joint in layout.joints:
        for sid, sign in ((joint.id, 1.0), (joint.shadow, -1.0)):
            if sid is None:
                continue
            # a horn is mounted on one of its spline's teeth: a whole number of ticks off
            offset = round(rng.uniform(-spread, spread) / RAD_PER_TICK) * RAD_PER_TICK
            out.append(Servo(sid, joint.model, mount_sign=sign, mount_offset=offset))
    return out
