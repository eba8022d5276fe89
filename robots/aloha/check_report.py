"""The consistency check's report: each mismatch with its size, and notes for the rest."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Tolerances:
    angle: float = 1e-4  # rad: axes, ranges of revolute joints, frame orientations
    length: float = 1e-4  # m: anchors, ranges of slide joints, frame positions


DEFAULT_TOLERANCES = Tolerances()


@dataclass
class Mismatch:
    what: str  # e.g. "range", "axis", "frame position"
    name: str  # the joint or frame
    urdf: Any
    mjcf: Any
    size: float  # how far apart, in `unit`
    unit: str
    detail: str = ""
    at: list[float] | None = None  # the joint vector (URDF units) of the worst configuration

    def __getitem__(self, key: str) -> Any:  # also readable as a mapping
        return asdict(self)[key]

    def line(self) -> str:
        extra = f" ({self.detail})" if self.detail else ""
        return (
            f"{self.what:<18} {self.name:<24} urdf {_fmt(self.urdf)}  mjcf {_fmt(self.mjcf)}  "
            f"size {self.size:.4g} {self.unit}{extra}"
        )


@dataclass
class CheckReport:
    urdf: str
    mjcf: str
    samples: int
    seed: int
    tolerances: Tolerances
    mismatches: list[Mismatch] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.mismatches

    def find(self, what: str, name: str | None = None) -> list[Mismatch]:
        return [m for m in self.mismatches if m.what == what and (name is None or m.name == name)]

    def to_dict(self) -> dict[str, Any]:
        return {
            "urdf": self.urdf,
            "mjcf": self.mjcf,
            "ok": self.ok,
            "samples": self.samples,
            "seed": self.seed,
            "tolerances": asdict(self.tolerances),
            "mismatches": [asdict(m) for m in self.mismatches],
            "notes": list(self.notes),
        }

    def format(self) -> str:
        head = f"URDF {self.urdf}\nMJCF {self.mjcf}\n"
        verdict = "agree" if self.ok else f"{len(self.mismatches)} mismatch(es) above tolerance"
        lines = [
            head + f"{verdict} (tolerance {self.tolerances.angle:g} rad, "
            f"{self.tolerances.length:g} m; {self.samples} configurations, seed {self.seed})"
        ]
        lines += [f"  {m.line()}" for m in self.mismatches]
        if self.notes:
            lines.append("notes:")
            lines += [f"  - {n}" for n in self.notes]
        return "\n".join(lines)


def round_list(x, nd: int = 6):
    return [round(float(v), nd) for v in np.ravel(x)]


def _fmt(x: Any) -> str:
    if isinstance(x, list):
        return "[" + ", ".join(f"{v:.5g}" for v in x) + "]"
    return str(x)
