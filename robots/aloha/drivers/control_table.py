"""The X-series control table (Protocol 2.0) as the ALOHA's servos have it, and its units.

Addresses and sizes are the e-manual's for the XM430-W350, XM540-W270 and XL430-W250 (the
ViperX 300 S followers and WidowX 250 S leaders); the three share one layout for every item
used here. The driver and the emulated servos both read this table, so they cannot disagree
on where a register is; tests/robots/emulator checks it against the e-manual's sample packets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Item:
    address: int
    size: int  # bytes, little-endian
    writable: bool = True
    eeprom: bool = False  # writable only with torque off
    signed: bool = False


MODEL_NUMBER = Item(0, 2, writable=False, eeprom=True)
FIRMWARE_VERSION = Item(6, 1, writable=False, eeprom=True)
ID = Item(7, 1, eeprom=True)
BAUD_RATE = Item(8, 1, eeprom=True)
RETURN_DELAY_TIME = Item(9, 1, eeprom=True)
DRIVE_MODE = Item(10, 1, eeprom=True)
OPERATING_MODE = Item(11, 1, eeprom=True)
SECONDARY_ID = Item(12, 1, eeprom=True)
HOMING_OFFSET = Item(20, 4, eeprom=True, signed=True)
CURRENT_LIMIT = Item(38, 2, eeprom=True)
VELOCITY_LIMIT = Item(44, 4, eeprom=True)
MAX_POSITION_LIMIT = Item(48, 4, eeprom=True)
MIN_POSITION_LIMIT = Item(52, 4, eeprom=True)
SHUTDOWN = Item(63, 1, eeprom=True)
TORQUE_ENABLE = Item(64, 1)
LED = Item(65, 1)
STATUS_RETURN_LEVEL = Item(68, 1)
HARDWARE_ERROR_STATUS = Item(70, 1, writable=False)
POSITION_P_GAIN = Item(84, 2)
BUS_WATCHDOG = Item(98, 1, signed=True)
GOAL_CURRENT = Item(102, 2, signed=True)
GOAL_VELOCITY = Item(104, 4, signed=True)
PROFILE_ACCELERATION = Item(108, 4)
PROFILE_VELOCITY = Item(112, 4)
GOAL_POSITION = Item(116, 4, signed=True)
MOVING = Item(122, 1, writable=False)
PRESENT_CURRENT = Item(126, 2, writable=False, signed=True)
PRESENT_VELOCITY = Item(128, 4, writable=False, signed=True)
PRESENT_POSITION = Item(132, 4, writable=False, signed=True)
PRESENT_INPUT_VOLTAGE = Item(144, 2, writable=False)
PRESENT_TEMPERATURE = Item(146, 1, writable=False)
TABLE_SIZE = 147

# Present current, velocity and position lie side by side: one sync read fetches all three.
PRESENT_BLOCK = (PRESENT_CURRENT.address, 10)

# Operating Mode (11)
CURRENT_MODE, VELOCITY_MODE, POSITION_MODE, EXTENDED_POSITION_MODE = 0, 1, 3, 4
CURRENT_BASED_POSITION_MODE, PWM_MODE = 5, 16
# Drive Mode (10), bit 0: reverse the direction of rotation (a shadow mounted mirrored)
DRIVE_REVERSE = 0x01
# Hardware Error Status (70): what the servo found wrong; only a reboot clears it.
HW_INPUT_VOLTAGE, HW_OVERHEATING, HW_ENCODER, HW_ELECTRICAL_SHOCK, HW_OVERLOAD = (
    0x01, 0x04, 0x08, 0x10, 0x20,
)
BAUD_1M = 3  # Baud Rate (8): 3 = 1 Mbps, the ALOHA's
WATCHDOG_UNIT_S = 0.020  # Bus Watchdog (98): 1..127 units of 20 ms; -1 = it fired

MODELS = {1020: "XM430-W350", 1120: "XM540-W270", 1060: "XL430-W250"}
MODEL_NUMBERS = {name: number for number, name in MODELS.items()}
# Current Limit (38) defaults, in units of 2.69 mA (XL430-W250 senses no current).
DEFAULT_CURRENT_LIMIT = {"XM430-W350": 1193, "XM540-W270": 2047, "XL430-W250": 0}

# Units
TICKS_PER_REV = 4096
CENTER = 2048  # the position that reads 0 rad
RAD_PER_TICK = 2 * math.pi / TICKS_PER_REV
VELOCITY_UNIT_RAD_S = 0.229 * 2 * math.pi / 60  # 0.229 rev/min
ACCEL_UNIT_RAD_S2 = 214.577 * 2 * math.pi / 3600  # 214.577 rev/min^2
CURRENT_UNIT_A = 0.00269


def ticks(rad: float) -> int:
    return int(round(CENTER + rad / RAD_PER_TICK))


def radians(position: int) -> float:
    return (position - CENTER) * RAD_PER_TICK


def to_bytes(item: Item, value: int) -> bytes:
    return int(value).to_bytes(item.size, "little", signed=item.signed)


def from_bytes(item: Item, data: bytes) -> int:
    return int.from_bytes(data[: item.size], "little", signed=item.signed)
