"""Which servo is which: the robot file (servos.yaml) as typed arm layouts."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from robots.aloha.description import JOINTS
from robots.aloha.driver import DriverError
from robots.aloha.drivers.control_table import MODEL_NUMBERS

DEFAULT_FILE = Path(__file__).resolve().parent / "servos.yaml"


@dataclass(frozen=True)
class JointServo:
    joint: str  # waist ... gripper (description.JOINTS)
    id: int
    model: str
    shadow: int | None = None  # a second servo on this joint, mounted mirrored


@dataclass(frozen=True)
class ArmLayout:
    kind: str  # vx300s, wx250s
    joints: tuple[JointServo, ...]  # in description.JOINTS order

    @property
    def ids(self) -> list[int]:
        """Every servo on the bus, masters and shadows, in ID order."""
        return sorted([j.id for j in self.joints] + [j.shadow for j in self.joints if j.shadow])

    def model_of(self, servo_id: int) -> str:
        for j in self.joints:
            if servo_id in (j.id, j.shadow):
                return j.model
        raise KeyError(servo_id)


def load_layouts(path: Path | str | None = None) -> tuple[int, dict[str, ArmLayout]]:
    """(baud rate, {arm kind: layout}) from a robot file; DriverError names what is wrong."""
    path = Path(path) if path else DEFAULT_FILE
    try:
        raw = yaml.safe_load(path.read_text())
        arms = {kind: _arm(kind, table) for kind, table in raw["arms"].items()}
        return int(raw.get("baud", 1_000_000)), arms
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as e:
        raise DriverError(f"servo file {path}: {type(e).__name__}: {e}") from None


def _arm(kind: str, table: dict) -> ArmLayout:
    if list(table) != list(JOINTS):
        raise ValueError(f"arm {kind} lists {list(table)}, expected {list(JOINTS)} in order")
    joints = []
    for name, entry in table.items():
        if entry["model"] not in MODEL_NUMBERS:
            raise ValueError(f"{kind}.{name}: unknown model {entry['model']!r} "
                             f"(known: {', '.join(MODEL_NUMBERS)})")
        joints.append(JointServo(name, int(entry["id"]), entry["model"],
                                 int(entry["shadow"]) if entry.get("shadow") else None))
    ids = [i for j in joints for i in (j.id, j.shadow) if i is not None]
    if len(set(ids)) != len(ids) or not all(0 <= i <= 252 for i in ids):
        raise ValueError(f"arm {kind}: servo IDs must be distinct, 0..252, got {ids}")
    return ArmLayout(kind, tuple(joints))
