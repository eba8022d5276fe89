"""One emulated X-series servo: its control table and what each instruction does to it.

The servo's shaft angle comes from the physics (rad, as mounted); its registers follow the
e-manual: Present Position = encoder (reversed by Drive Mode bit 0) + Homing Offset, Goal
Position in the same frame; EEPROM items (below address 64) refuse writes while the torque
is on; a hardware error turns the torque off, sets the alert bit of every status packet and
is cleared only by a reboot; the Bus Watchdog stops the servo and locks its goals when no
instruction reached it in time.
"""

from __future__ import annotations

import math

from robots.aloha.drivers import control_table as ct
from robots.aloha.emulator import protocol2 as p2

GOALS = (ct.GOAL_CURRENT, ct.GOAL_VELOCITY, ct.GOAL_POSITION, ct.Item(100, 2, signed=True))
MODES = {ct.CURRENT_MODE, ct.VELOCITY_MODE, ct.POSITION_MODE, ct.EXTENDED_POSITION_MODE,
         ct.CURRENT_BASED_POSITION_MODE, ct.PWM_MODE}
_ITEMS = [v for v in vars(ct).values() if isinstance(v, ct.Item)] + [GOALS[-1]]
_AT = {item.address: item for item in _ITEMS}
REBOOT_S = 0.1  # deaf while it restarts


class Servo:
    def __init__(self, servo_id: int, model: str, mount_sign: float = 1.0,
                 mount_offset: float = 0.0):
        self.id, self.model = servo_id, model
        self.mount_sign, self.mount_offset = mount_sign, mount_offset  # joint -> shaft
        self.mem = bytearray(ct.TABLE_SIZE)
        self.shaft = mount_offset  # rad, set by the physics
        self.last_heard = -math.inf  # when an instruction last reached it (the watchdog's)
        self.deaf_until = -math.inf
        self.watchdog_fired_at: float | None = None
        self._set(ct.MODEL_NUMBER, ct.MODEL_NUMBERS[model])
        self._set(ct.FIRMWARE_VERSION, 45)
        self._set(ct.ID, servo_id)
        self._set(ct.BAUD_RATE, ct.BAUD_1M)
        self._set(ct.RETURN_DELAY_TIME, 0)
        self._set(ct.OPERATING_MODE, ct.POSITION_MODE)
        self._set(ct.SECONDARY_ID, 255)
        self._set(ct.CURRENT_LIMIT, ct.DEFAULT_CURRENT_LIMIT[model])
        self._set(ct.VELOCITY_LIMIT, 200)
        self._set(ct.MAX_POSITION_LIMIT, 4095)
        self._set(ct.SHUTDOWN, ct.HW_OVERHEATING | ct.HW_ELECTRICAL_SHOCK | ct.HW_OVERLOAD)
        self._power_on()

    # ---- registers ---------------------------------------------------------------------

    def get(self, item: ct.Item) -> int:
        return ct.from_bytes(item, self.mem[item.address:item.address + item.size])

    def _set(self, item: ct.Item, value: int) -> None:
        self.mem[item.address:item.address + item.size] = ct.to_bytes(item, value)

    def _power_on(self) -> None:
        """RAM to its defaults (power-up or reboot): torque off, no error, goal = present."""
        self.mem[ct.TORQUE_ENABLE.address:] = bytes(ct.TABLE_SIZE - ct.TORQUE_ENABLE.address)
        self._set(ct.STATUS_RETURN_LEVEL, 2)
        self._set(ct.POSITION_P_GAIN, 800)
        self._set(ct.PRESENT_INPUT_VOLTAGE, 120)
        self._set(ct.PRESENT_TEMPERATURE, 38)
        self.watchdog_fired_at = None
        self.set_present(self.shaft, 0.0, 0.0)
        self._set(ct.GOAL_POSITION, self.get(ct.PRESENT_POSITION))

    def get_present_rad(self) -> float:
        return ct.radians(self.get(ct.PRESENT_POSITION))

    @property
    def torque(self) -> bool:
        return self.get(ct.TORQUE_ENABLE) == 1

    @property
    def hardware_error(self) -> int:
        return self.get(ct.HARDWARE_ERROR_STATUS)

    def _sign(self) -> int:
        return -1 if self.get(ct.DRIVE_MODE) & ct.DRIVE_REVERSE else 1

    # ---- the physics' side -------------------------------------------------------------

    def set_present(self, shaft: float, velocity: float, current_a: float) -> None:
        self.shaft, self._velocity, self._current = shaft, velocity, current_a
        s, offset = self._sign(), self.get(ct.HOMING_OFFSET)
        self._set(ct.PRESENT_POSITION, ct.ticks(s * shaft) + offset)
        self._set(ct.PRESENT_VELOCITY, round(s * velocity / ct.VELOCITY_UNIT_RAD_S))
        self._set(ct.PRESENT_CURRENT, max(-32768, min(32767, round(s * current_a
                                                                    / ct.CURRENT_UNIT_A))))
        moving = abs(self.get(ct.GOAL_POSITION) - self.get(ct.PRESENT_POSITION)) > 10
        self._set(ct.MOVING, int(self.torque and moving))

    def goal_shaft(self) -> float | None:
        """Where the servo drives its shaft (rad), or None when it does not (torque off)."""
        if not self.torque:
            return None
        goal = self.get(ct.GOAL_POSITION) - self.get(ct.HOMING_OFFSET)
        return self._sign() * ct.radians(goal)

    def goal_joint(self) -> float | None:
        """The goal as the joint's angle (the servo's mounting undone), None if not driven."""
        goal = self.goal_shaft()
        return None if goal is None else (goal - self.mount_offset) / self.mount_sign

    def goal_current_a(self) -> float | None:
        """The current cap of current-based position mode (A), None in other modes."""
        if self.get(ct.OPERATING_MODE) != ct.CURRENT_BASED_POSITION_MODE:
            return None
        limit = self.get(ct.CURRENT_LIMIT)
        return min(abs(self.get(ct.GOAL_CURRENT)), limit) * ct.CURRENT_UNIT_A

    def fail(self, bits: int) -> None:
        """A hardware error (an overload): the torque goes off if Shutdown says so."""
        self._set(ct.HARDWARE_ERROR_STATUS, self.hardware_error | bits)
        if bits & self.get(ct.SHUTDOWN):
            self._set(ct.TORQUE_ENABLE, 0)

    def tick(self, now: float) -> None:
        """The Bus Watchdog: torque on and no instruction for longer than its setting: stop."""
        wd = self.get(ct.BUS_WATCHDOG)
        limit = wd * ct.WATCHDOG_UNIT_S
        if wd > 0 and self.torque and now - self.last_heard > limit:
            self._set(ct.GOAL_POSITION, self.get(ct.PRESENT_POSITION))  # stop, and hold
            self._set(ct.BUS_WATCHDOG, -1)
            self.watchdog_fired_at = self.last_heard + limit

    # ---- instructions --------------------------------------------------------------------

    def status(self, error: int = 0, params: bytes = b"") -> bytes:
        alert = p2.ALERT if self.hardware_error else 0
        return p2.status(self.id, error | alert, params)

    def ping(self) -> bytes:
        return self.status(0, self.mem[0:2] + self.mem[6:7])

    def read(self, address: int, length: int) -> bytes:
        if length < 1 or address + length > ct.TABLE_SIZE:
            return self.status(p2.ERR_ACCESS)
        return self.status(0, bytes(self.mem[address:address + length]))

    def write(self, address: int, data: bytes) -> int:
        """Write `data` at `address`, all of it or nothing; the error number (0: done)."""
        items, error = self._items(address, len(data))
        if error:
            return error
        values = {}
        for item in items:
            value = ct.from_bytes(item, data[item.address - address:])
            error = self._refuse(item, value)
            if error:
                return error
            values[item] = value
        for item, value in values.items():
            self._set(item, value)
            if item == ct.BUS_WATCHDOG and value == 0:
                self.watchdog_fired_at = None
        if {ct.DRIVE_MODE, ct.HOMING_OFFSET} & set(values):  # the frame of every reading
            self.set_present(self.shaft, self._velocity, self._current)
        return 0

    def reboot(self, now: float) -> bytes:
        reply = self.status(0)  # answered before it restarts
        self._set(ct.HARDWARE_ERROR_STATUS, 0)
        self._power_on()
        self.deaf_until = now + REBOOT_S
        return reply

    def _items(self, address: int, length: int) -> tuple[list[ct.Item], int]:
        """The items that [address, address + length) covers whole, or an error number."""
        items, at, end = [], address, address + length
        if end > ct.TABLE_SIZE or length < 1:
            return [], p2.ERR_ACCESS
        while at < end:
            item = _AT.get(at)
            if item is None:
                at += 1  # a reserved byte: written without effect
                continue
            if at + item.size > end:
                return [], p2.ERR_DATA_LENGTH
            items.append(item)
            at += item.size
        return items, 0

    def _refuse(self, item: ct.Item, value: int) -> int:
        """Why the servo refuses `value` for `item` (an error number), 0 if it takes it."""
        if not item.writable or (item.eeprom and self.torque):
            return p2.ERR_ACCESS
        if item in GOALS and self.get(ct.BUS_WATCHDOG) == -1:
            return p2.ERR_DATA_RANGE  # goals are read-only until the watchdog is cleared
        if item == ct.TORQUE_ENABLE:
            if value not in (0, 1):
                return p2.ERR_DATA_RANGE
            return p2.ERR_RESULT_FAIL if value and self.hardware_error else 0
        if item == ct.OPERATING_MODE and value not in MODES:
            return p2.ERR_DATA_RANGE
        if item == ct.BUS_WATCHDOG and not 0 <= value <= 127:
            return p2.ERR_DATA_RANGE
        if item == ct.HOMING_OFFSET and abs(value) > 1044479:
            return p2.ERR_DATA_RANGE
        if item in (ct.PROFILE_VELOCITY, ct.PROFILE_ACCELERATION) and value > 32767:
            return p2.ERR_DATA_RANGE
        if item == ct.GOAL_CURRENT and abs(value) > self.get(ct.CURRENT_LIMIT):
            return p2.ERR_DATA_LIMIT
        if item == ct.GOAL_POSITION:
            return self._refuse_position(value)
        return 0

    def _refuse_position(self, value: int) -> int:
        if self.get(ct.OPERATING_MODE) == ct.POSITION_MODE:
            lo, hi = self.get(ct.MIN_POSITION_LIMIT), self.get(ct.MAX_POSITION_LIMIT)
            return 0 if lo <= value <= hi else p2.ERR_DATA_LIMIT
        return 0 if abs(value) <= 1048575 else p2.ERR_DATA_RANGE
