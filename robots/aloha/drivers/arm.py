"""One arm on its bus: configuring its servos, torque, reading joints, writing goals, and
keeping it healthy (a servo in hardware error rebooted, a fired bus watchdog re-armed).

Joint values are the real robot's (rad; the gripper as the description's real gripper motor
angle). A shadow gets its master's goal in the same Sync Write, in its own frame: reversed by
its drive mode and offset by its homing offset, it reads what its master reads.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from robots.aloha.description import GripperMap
from robots.aloha.driver import DriverError
from robots.aloha.drivers import control_table as ct
from robots.aloha.drivers.bus import Bus
from robots.aloha.drivers.calibration import ArmCalibration
from robots.aloha.drivers.layout import ArmLayout

HW_NAMES = {ct.HW_INPUT_VOLTAGE: "input voltage", ct.HW_OVERHEATING: "overheating",
            ct.HW_ENCODER: "motor encoder", ct.HW_ELECTRICAL_SHOCK: "electrical shock",
            ct.HW_OVERLOAD: "overload"}
HEALTH = (ct.HARDWARE_ERROR_STATUS.address,
          ct.BUS_WATCHDOG.address + 1 - ct.HARDWARE_ERROR_STATUS.address)


@dataclass
class ArmSettings:
    watchdog_s: float = 0.1  # servos stop by themselves after this long without a packet
    # The servos' own profile stays above the stack's limits (ruckig shapes the motion; a
    # tighter servo profile would lag it), but still caps a runaway goal.
    profile_velocity: float = 1.5 * math.pi  # rad/s
    profile_acceleration: float = 20.0  # rad/s^2
    gripper_current_limit: int = 300  # units of 2.69 mA (ALOHA's follower gripper)
    max_reboots: int = 3  # per open(): a servo that keeps failing is a fault to report


class Arm:
    def __init__(self, name: str, bus: Bus, layout: ArmLayout, cal: ArmCalibration,
                 gripper: GripperMap, settings: ArmSettings, driven: bool):
        self.name, self.bus, self.layout, self.cal = name, bus, layout, cal
        self.gripper, self.settings, self.driven = gripper, settings, driven
        self.ids = layout.ids
        self.reboots = 0
        self.armed = False  # the bus watchdog (see arm_watchdog)
        self.events: list[str] = []  # what the arm did on its own (reboots, re-arms)

    # ---- open ------------------------------------------------------------------------------

    def open(self) -> None:
        """Ping and check every servo, configure it (torque off first), torque on if driven."""
        self.bus.open()
        for i in self.ids:
            model, alert = self._ping(i)
            want = self.layout.model_of(i)
            if ct.MODELS.get(model) != want:
                raise DriverError(f"{self.name}: id {i} is model {model} "
                                  f"({ct.MODELS.get(model, 'unknown')}), the servo file says "
                                  f"{want}: fix servos.yaml or the servo's ID")
            if alert:
                self._reboot(i, self.bus.read(ct.HARDWARE_ERROR_STATUS, i))
        self.torque(False)
        for i in self.ids:
            self._configure_eeprom(i)
        if self.driven:
            self.torque(True)
        else:  # leaders are moved by hand: no torque, but the watchdog still watches
            for i in self.ids:
                self._configure_ram(i)

    def _ping(self, i: int, tries: int = 3) -> tuple[int, bool]:
        """A ping may be lost on a noisy bus; a servo that misses three is not there."""
        for k in range(tries):
            try:
                return self.bus.ping(i)
            except DriverError:
                if k == tries - 1 or not self.bus.is_open:
                    raise
        raise AssertionError("unreachable")

    def _configure_eeprom(self, i: int) -> None:
        b, gripper_id = self.bus, self.layout.joints[-1].id
        b.write(ct.RETURN_DELAY_TIME, i, 0)  # answer at once: the bus's time is the loop's
        b.write(ct.DRIVE_MODE, i, self.cal.drive_mode(self.layout, i))
        b.write(ct.HOMING_OFFSET, i, self.cal.offset(i))
        if self.driven and i == gripper_id:
            # current-based position: the gripper squeezes an object with a bounded force
            b.write(ct.OPERATING_MODE, i, ct.CURRENT_BASED_POSITION_MODE)
            b.write(ct.CURRENT_LIMIT, i, self.settings.gripper_current_limit)
        else:
            b.write(ct.OPERATING_MODE, i, ct.POSITION_MODE)

    def _configure_ram(self, i: int) -> None:
        """Profiles, the gripper's current, goal = present; the watchdog cleared, and armed
        again if it was (it unlocks the goals, so it goes first)."""
        s, b = self.settings, self.bus
        b.write(ct.BUS_WATCHDOG, i, 0)
        b.write(ct.PROFILE_VELOCITY, i, max(1, round(s.profile_velocity
                                                     / ct.VELOCITY_UNIT_RAD_S)))
        b.write(ct.PROFILE_ACCELERATION, i, max(1, round(s.profile_acceleration
                                                         / ct.ACCEL_UNIT_RAD_S2)))
        if self.driven and i == self.layout.joints[-1].id:
            b.write(ct.GOAL_CURRENT, i, self.settings.gripper_current_limit)
        b.write(ct.GOAL_POSITION, i, b.read(ct.PRESENT_POSITION, i))  # no jump at torque on
        if self.armed:
            b.write(ct.BUS_WATCHDOG, i, self._watchdog_units())

    def arm_watchdog(self) -> None:
        """From the first command on: a bus that goes quiet for watchdog_s stops the arm.
        (Armed at open(), it would fire while the stack is still loading its policy.)"""
        self.bus.sync_write(ct.BUS_WATCHDOG, {i: self._watchdog_units() for i in self.ids})
        self.armed = True

    def _watchdog_units(self) -> int:
        return max(1, min(127, round(self.settings.watchdog_s / ct.WATCHDOG_UNIT_S)))

    def torque(self, on: bool) -> None:
        """On: base to tip, each joint's goal set to where it is first, master and shadow
        together. Off: tip to base, so the heavy joints hold the arm the longest."""
        joints = self.layout.joints if on else self.layout.joints[::-1]
        for j in joints:
            ids = [j.id] + ([j.shadow] if j.shadow else [])
            if on:
                for i in ids:
                    self._configure_ram(i)
            self.bus.sync_write(ct.TORQUE_ENABLE, {i: int(on) for i in ids})
            if not on:  # a sync write has no reply: check that each really let go
                for i in ids:
                    if self.bus.read(ct.TORQUE_ENABLE, i) != 0:
                        raise DriverError(f"{self.name}: id {i} kept its torque on")

    # ---- each control step ------------------------------------------------------------------

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities (7 each) from one Sync Read of the present block."""
        addr, length = ct.PRESENT_BLOCK
        data = self.bus.sync_read(addr, length, self.ids)
        q, qd = np.empty(7), np.empty(7)
        for k, j in enumerate(self.layout.joints):
            raw = data[j.id]
            q[k] = ct.radians(ct.from_bytes(ct.PRESENT_POSITION, raw[6:10]))
            qd[k] = ct.from_bytes(ct.PRESENT_VELOCITY, raw[2:6]) * ct.VELOCITY_UNIT_RAD_S
        if self.cal.gripper is not None:  # this arm's gripper ends onto the description's
            g = self.cal.gripper
            span = (self.gripper.open - self.gripper.closed) / (g.open - g.closed)
            q[6] = self.gripper.closed + (q[6] - g.closed) * span
            qd[6] *= span
        return q, qd

    def write(self, q: np.ndarray) -> None:
        """Goal positions for all servos in one Sync Write; refused whole if any is off."""
        q = np.asarray(q, dtype=np.float64).copy()
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise DriverError(f"{self.name}: goal {q!r} is not 7 finite joint values: not sent")
        if self.cal.gripper is not None:
            g = self.cal.gripper
            q[6] = g.closed + (q[6] - self.gripper.closed) * (g.open - g.closed) / (
                self.gripper.open - self.gripper.closed)
        goals = {}
        for k, j in enumerate(self.layout.joints):
            tick = ct.ticks(q[k])
            if k < 6 and not 0 <= tick <= 4095:  # position mode's range
                raise DriverError(f"{self.name}: {j.joint} goal {q[k]:.3f} rad is outside "
                                  "the servo's range: not sent")
            goals[j.id] = tick
            if j.shadow:
                goals[j.shadow] = tick
        self.bus.sync_write(ct.GOAL_POSITION, goals)

    # ---- health --------------------------------------------------------------------------------

    def check_health(self) -> None:
        """Hardware errors and fired watchdogs: fix each, and raise to say what happened."""
        data = self.bus.sync_read(*HEALTH, self.ids)
        fixed = []
        for i in self.ids:
            hw, watchdog = data[i][0], ct.from_bytes(ct.BUS_WATCHDOG, data[i][-1:])
            if hw:
                self._reboot(i, hw)
                fixed.append(f"id {i} {_hw_text(hw)}: rebooted")
            elif watchdog == -1:
                self._configure_ram(i)
                fixed.append(f"id {i} bus watchdog had stopped it: re-armed")
        if fixed:
            self.events.extend(fixed)
            raise DriverError(f"{self.name}: " + "; ".join(fixed))

    def _reboot(self, i: int, hw: int) -> None:
        if self.reboots >= self.settings.max_reboots:
            raise DriverError(f"{self.name}: id {i} {_hw_text(hw)} again after "
                              f"{self.reboots} reboots: check the arm before running on")
        self.reboots += 1
        self.bus.reboot(i)
        deadline = time.monotonic() + 1.0
        while True:  # a servo is deaf while it restarts
            try:
                self.bus.ping(i)
                break
            except DriverError:
                if time.monotonic() > deadline:
                    raise
        self._configure_eeprom(i)  # EEPROM survives a reboot; writing it again is harmless
        self._configure_ram(i)
        if self.driven:
            self.bus.sync_write(ct.TORQUE_ENABLE, {i: 1})


def _hw_text(hw: int) -> str:
    names = [n for bit, n in HW_NAMES.items() if hw & bit]
    return f"hardware error 0x{hw:02x} ({', '.join(names) or 'unknown'})"
