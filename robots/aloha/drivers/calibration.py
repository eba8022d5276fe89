"""A robot's calibration: per servo its homing offset and drive mode, per arm its gripper.

Written by `stack calibrate` (the arms resting in a known pose), read by the Dynamixel
driver at open(). Homing offsets make each servo read its joint's angle (0 at the
description's zero); drive modes reverse the mirrored shadows; a gripper's `closed` and
`open` are its motor's readings at the two ends (rad), which the driver maps onto the
description's real gripper range, so that the stack's 0..1 means closed..open on every arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from robots.aloha.driver import DriverError
from robots.aloha.drivers.layout import ArmLayout

ARMS = ("follower_left", "follower_right", "leader_left", "leader_right")


@dataclass
class GripperEnds:
    closed: float  # rad, motor reading fully closed
    open: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.closed) and math.isfinite(self.open)
                and abs(self.open - self.closed) > 0.05):
            raise ValueError(f"gripper closed {self.closed!r} and open {self.open!r} must be "
                             "finite motor angles at least 0.05 rad apart")


@dataclass
class ArmCalibration:
    homing_offsets: dict[int, int] = field(default_factory=dict)  # servo id -> ticks
    drive_modes: dict[int, int] = field(default_factory=dict)  # servo id -> Drive Mode (10)
    gripper: GripperEnds | None = None  # None: the description's real gripper range

    def offset(self, servo_id: int) -> int:
        return int(self.homing_offsets.get(servo_id, 0))

    def drive_mode(self, layout: ArmLayout, servo_id: int) -> int:
        """Shadows run reversed unless the file says otherwise."""
        shadows = {j.shadow for j in layout.joints if j.shadow}
        return int(self.drive_modes.get(servo_id, 1 if servo_id in shadows else 0))


def load_calibration(path: Path | str | None) -> dict[str, ArmCalibration]:
    """{arm: calibration}; no path, or no file there: every arm uncalibrated (offsets 0)."""
    if not path or not Path(path).is_file():
        return {arm: ArmCalibration() for arm in ARMS}
    try:
        raw = yaml.safe_load(Path(path).read_text()) or {}
        arms = raw.get("arms", {})
        unknown = set(arms) - set(ARMS)
        if unknown:
            raise ValueError(f"unknown arm {sorted(unknown)[0]!r} (arms: {', '.join(ARMS)})")
        return {arm: _arm(arms.get(arm) or {}) for arm in ARMS}
    except (OSError, yaml.YAMLError, TypeError, ValueError, AttributeError) as e:
        raise DriverError(f"calibration {path}: {e}: fix it or run `stack calibrate`") from None


def _arm(raw: dict) -> ArmCalibration:
    grip = raw.get("gripper")
    offsets = {int(k): int(v) for k, v in (raw.get("homing_offsets") or {}).items()}
    if any(abs(v) > 1044479 for v in offsets.values()):
        raise ValueError("a homing offset is beyond the servo's +-1044479 ticks")
    return ArmCalibration(
        homing_offsets=offsets,
        drive_modes={int(k): int(v) for k, v in (raw.get("drive_modes") or {}).items()},
        gripper=GripperEnds(float(grip["closed"]), float(grip["open"])) if grip else None,
    )


def save_calibration(path: Path | str, arms: dict[str, ArmCalibration], note: str = "") -> None:
    out = {"arms": {}}
    for arm, cal in arms.items():
        entry: dict = {"homing_offsets": dict(sorted(cal.homing_offsets.items())),
                       "drive_modes": dict(sorted(cal.drive_modes.items()))}
        if cal.gripper is not None:
            entry["gripper"] = {"closed": cal.gripper.closed, "open": cal.gripper.open}
        out["arms"][arm] = entry
    head = "# Dynamixel calibration, written by `stack calibrate`" + (f": {note}" if note else "")
    Path(path).write_text(head + "\n" + yaml.safe_dump(out, sort_keys=False))
