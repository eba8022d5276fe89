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
from robots.aloha.emulator.cameras import MjpegServer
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
                 faults: list[str] = (),
                 cameras: Callable[[], dict[str, np.ndarray]] | None = None,
                 camera_hz: float = 10.0, camera_names: tuple[str, ...] = ()):
        """`leaders(t)` gives the leaders' 14 joints (real units) at monotonic time t;
        `mount_offsets` (rad) spreads each servo's horn angle at random (seeded), as assembly
        does, so that an uncalibrated arm reads off; `faults` are wire-fault specs
        (faults.py); `cameras()` renders each camera's RGB frame, every 1/camera_hz s."""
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
        self.frames, self.camera_names = cameras, tuple(camera_names)
        self.camera_every = max(1, round(1.0 / (camera_hz * physics.dt)))
        self.camera_hz = 1.0 / (self.camera_every * physics.dt)
        self.video = MjpegServer(self.camera_names) if cameras and camera_names else None
        self.plan = FaultPlan([parse_fault(f, tuple(PORT_NAMES)) for f in faults], self.buses)
        self.events: list[Event] = []
        self.loops = 0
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
        if self.video is not None:
            self.video.start()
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
        for bus in self.buses.values():
            bus.stop()
        if self.video is not None:
            self.video.stop()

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
        out = {
            "backend": "real",
            "control_hz": 50.0,
            "cameras": list(self.camera_names if self.video is not None else ()),
            "real": {"driver": DRIVER, "device": self.port("follower_left"),
                     "driver_args": args, "open_timeout_s": 10.0, "reply_timeout_s": 0.1},
        }
        if self.video is not None:  # the stack's staleness monitors expect this frame rate
            out["twin"] = {"camera": {"rate_hz": round(self.camera_hz, 3)}}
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
        """The physics loop at the physics' step, until stop() (or `duration` seconds)."""
        dt = self.physics.dt
        next_t = time.monotonic()
        end = math.inf if duration is None else next_t + duration
        while not self._stop.is_set() and time.monotonic() < end:
            now = time.monotonic()
            self._run_faults(now)
            self.physics.step(self._targets(now))
            self._sense(now)
            if self.video is not None and self.loops % self.camera_every == 0:
                for name, rgb in self.frames().items():  # rendered here: MuJoCo is not
                    self.video.publish(name, rgb)        # thread-safe, this loop steps it
            self.loops += 1
            next_t += dt
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                next_t = time.monotonic()  # behind: do not try to catch up in a burst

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
            if self.leaders is not None:
                lq = np.asarray(self.leaders(now), dtype=np.float64)[7 * s:7 * s + 7]
                self._report(f"leader_{side}", lq, np.zeros(7))
                self._tick_all(f"leader_{side}", now)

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
