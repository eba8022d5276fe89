"""The ALOHA, described once: joints, ranges, motion limits, home pose, grippers, cameras.

Kinematics (joint names and order, axes, ranges, velocity limits, forward kinematics of the
gripper frames) come from the URDF through yourdfpy; `description.yaml` adds what a URDF
does not hold (acceleration and jerk bounds, the home pose, each backend's gripper unit).

Every array here is in the stack's units (DESIGN.md section 4): 14 joints, arm joints in
radians, grippers normalized to [0, 1] (0 closed, 1 open). A backend converts to its own
unit with `to_native` / `from_native`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np
import yaml
import yourdfpy

from robots.aloha.errors import RobotError

HERE = Path(__file__).resolve().parent
DEFAULT_YAML = HERE / "description.yaml"

SIDES = ("left", "right")
ARM_JOINTS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")
JOINTS = (*ARM_JOINTS, "gripper")  # one arm's slots in the joint vector
# The joint vector and the cameras (DESIGN.md section 4): their one home. twin/ and policy/
# cannot import robots/ and spell the same names; tests/robots/test_description.py checks them.
JOINT_NAMES = tuple(f"{side}_{j}" for side in SIDES for j in JOINTS)
GRIPPER_INDEX = (6, 13)
ARM_INDEX = tuple(i for i in range(14) if i not in GRIPPER_INDEX)
CAMERAS = ("cam_high", "cam_left_wrist", "cam_right_wrist")  # the ALOHA dataset names
ROOT_LINK = "world"


def gripper_frame(side: str) -> str:
    """The URDF link at the pinch point between the fingertips."""
    return f"{side}/ee_gripper_link"


@dataclass
class GripperMapConfig:
    unit: str
    closed: float
    open: float


@dataclass
class DescriptionConfig:
    home: dict[str, float]
    amax: dict[str, float]
    jmax: dict[str, float]
    grippers: dict[str, GripperMapConfig]
    urdf: str = "urdf/aloha_vx300s.urdf"
    control_hz: float = 50.0
    cameras: list[str] = field(default_factory=lambda: list(CAMERAS))


@dataclass(frozen=True)
class GripperMap:
    """A backend's gripper unit: `closed` maps to 0, `open` to 1, linearly."""

    backend: str
    unit: str
    closed: float
    open: float

    @property
    def span(self) -> float:
        return self.open - self.closed

    def normalize(self, native):
        return (np.asarray(native, dtype=np.float64) - self.closed) / self.span

    def denormalize(self, normalized):
        return self.closed + np.asarray(normalized, dtype=np.float64) * self.span


class AlohaDescription:
    """The bimanual ALOHA. Arrays are float64[14] in joint-vector order (DESIGN.md section 4)."""

    def __init__(self, cfg: DescriptionConfig, base_dir: Path = HERE):
        if not isinstance(cfg.urdf, str) or not (
            isinstance(cfg.cameras, list | tuple) and all(isinstance(c, str) for c in cfg.cameras)
        ):
            raise ValueError("description: 'urdf' must be a path and 'cameras' a list of names")
        self.config = cfg
        self.urdf_path = (base_dir / cfg.urdf).resolve()
        self.control_hz = float(cfg.control_hz)
        self.dt = 1.0 / self.control_hz
        self.cameras = tuple(cfg.cameras)
        self.joint_names = JOINT_NAMES
        self.gripper_index = GRIPPER_INDEX
        self.arm_index = ARM_INDEX
        for where, table in (("home", cfg.home), ("amax", cfg.amax), ("jmax", cfg.jmax)):
            _check_keys(table, where)
        self.grippers = {
            name: GripperMap(name, g.unit, g.closed, g.open) for name, g in cfg.grippers.items()
        }
        for g in self.grippers.values():
            if not np.isfinite(g.span) or abs(g.span) < 1e-9:
                raise ValueError(
                    f"description: grippers.{g.backend}: closed and open must differ "
                    f"(got {g.closed} and {g.open})"
                )

        urdf = self.urdf
        missing = [n for n in JOINT_NAMES if n not in urdf.joint_map]
        if missing:
            raise ValueError(
                f"URDF {self.urdf_path} lacks joints {missing}: the stack expects {JOINT_NAMES}"
            )
        joints = [urdf.joint_map[n] for n in JOINT_NAMES]
        self.axes = np.array([j.axis for j in joints], dtype=np.float64)
        native_lo = np.array([j.limit.lower for j in joints], dtype=np.float64)
        native_hi = np.array([j.limit.upper for j in joints], dtype=np.float64)
        native_v = np.array([j.limit.velocity for j in joints], dtype=np.float64)
        # The URDF's gripper joint is the finger opening in metres: its range is the map
        # from that unit to the stack's [0, 1].
        gi = list(GRIPPER_INDEX)
        self.grippers["urdf"] = GripperMap(
            "urdf", "m (finger opening, per the URDF)", native_lo[6], native_hi[6]
        )
        self.urdf_ranges = np.stack([native_lo, native_hi], axis=1)  # native URDF units
        self.lo, self.hi = native_lo.copy(), native_hi.copy()
        self.lo[gi], self.hi[gi] = 0.0, 1.0
        self.vmax = native_v.copy()
        self.vmax[gi] = native_v[gi] / self.grippers["urdf"].span
        self.amax = self._per_joint(cfg.amax)
        self.jmax = self._per_joint(cfg.jmax)
        self.home = self._per_joint(cfg.home)
        if np.any(self.home < self.lo) or np.any(self.home > self.hi):
            bad = [
                JOINT_NAMES[i]
                for i in np.flatnonzero((self.home < self.lo) | (self.home > self.hi))
            ]
            raise ValueError(f"description: home pose is outside the joint ranges at {bad}")
        for name, arr in (("velocity", self.vmax), ("amax", self.amax), ("jmax", self.jmax)):
            if not np.all(np.isfinite(arr) & (arr > 0)):
                raise ValueError(f"description: every {name} limit must be a positive number")

    # ---- kinematics -------------------------------------------------------------------------

    @cached_property
    def urdf(self) -> yourdfpy.URDF:
        if not self.urdf_path.exists():
            raise ValueError(
                f"URDF {self.urdf_path} does not exist: check `urdf` in the description"
            )
        return yourdfpy.URDF.load(str(self.urdf_path), load_meshes=False, build_scene_graph=True)

    def urdf_cfg(self, q: np.ndarray) -> dict[str, float]:
        """Stack-unit joints as the URDF's configuration (gripper in metres)."""
        native = self.to_native(q, "urdf")
        return dict(zip(JOINT_NAMES, native.tolist(), strict=True))

    def frames(self, q: np.ndarray, links: list[str]) -> dict[str, np.ndarray]:
        """World poses (4x4) of URDF links at joint vector `q` (stack units)."""
        self.urdf.update_cfg(self.urdf_cfg(q))
        return {name: np.array(self.urdf.get_transform(name, ROOT_LINK)) for name in links}

    def gripper_poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World pose (4x4) of each gripper frame, keyed by side."""
        poses = self.frames(q, [gripper_frame(s) for s in SIDES])
        return {s: poses[gripper_frame(s)] for s in SIDES}

    # ---- units ------------------------------------------------------------------------------

    def gripper(self, backend: str | GripperMap) -> GripperMap:
        if isinstance(backend, GripperMap):
            return backend
        try:
            return self.grippers[backend]
        except KeyError:
            raise ValueError(
                f"no gripper mapping for backend '{backend}': add grippers.{backend} to the "
                f"description (known: {', '.join(self.grippers)})"
            ) from None

    def to_native(self, q: np.ndarray, backend: str | GripperMap) -> np.ndarray:
        """Stack units -> a backend's units (grippers denormalized; arm joints unchanged)."""
        out = np.array(q, dtype=np.float64).copy()
        gi = list(GRIPPER_INDEX)
        out[..., gi] = self.gripper(backend).denormalize(out[..., gi])
        return out

    def from_native(self, q_native: np.ndarray, backend: str | GripperMap) -> np.ndarray:
        out = np.array(q_native, dtype=np.float64).copy()
        gi = list(GRIPPER_INDEX)
        out[..., gi] = self.gripper(backend).normalize(out[..., gi])
        return out

    def velocity_from_native(self, qd_native: np.ndarray, backend: str | GripperMap) -> np.ndarray:
        out = np.array(qd_native, dtype=np.float64).copy()
        gi = list(GRIPPER_INDEX)
        out[..., gi] = out[..., gi] / self.gripper(backend).span
        return out

    def native_ranges(self, backend: str | GripperMap) -> dict[str, tuple[float, float]]:
        """{joint name: (lo, hi)} in a backend's units (e.g. for twin.make_world(joint_ranges=))."""
        lo, hi = self.to_native(self.lo, backend), self.to_native(self.hi, backend)
        return {
            n: (float(min(a, b)), float(max(a, b)))
            for n, a, b in zip(JOINT_NAMES, lo, hi, strict=True)
        }

    def clip(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lo, self.hi)

    def _per_joint(self, table: dict[str, float]) -> np.ndarray:
        return np.array([float(table[j]) for _ in SIDES for j in JOINTS], dtype=np.float64)


def check_command(q: np.ndarray) -> np.ndarray:
    """A command as float64[14], or ValueError: the robot never receives NaN or a bad shape."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (14,):
        raise ValueError(f"command has shape {q.shape}: give 14 joint targets")
    bad = np.flatnonzero(~np.isfinite(q))
    if bad.size:
        raise ValueError(f"command holds NaN/Inf at joints {bad.tolist()}: nothing was sent")
    return q


def _check_keys(table: dict[str, float], where: str) -> None:
    if not isinstance(table, dict):
        raise ValueError(f"description: '{where}' must map each joint to a number")
    bad = [k for k, v in table.items() if isinstance(v, bool) or not isinstance(v, int | float)]
    if bad:
        raise ValueError(f"description: '{where}.{bad[0]}' must be a number, "
                         f"got {table[bad[0]]!r}")
    missing = [j for j in JOINTS if j not in table]
    extra = [k for k in table if k not in JOINTS]
    if missing or extra:
        raise ValueError(
            f"description: '{where}' must give exactly the joints {', '.join(JOINTS)}"
            + (f"; missing {missing}" if missing else "")
            + (f"; unknown {extra}" if extra else "")
        )


def load_description(path: Path | str | None = None) -> AlohaDescription:
    """The ALOHA description (the shipped one unless `path` names another YAML); any
    problem with the file is one RobotError naming it."""
    if path is None:
        return _default()
    return _load(Path(path))


def _load(path: Path) -> AlohaDescription:
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as e:
        raise RobotError(f"description {path}: {e.strerror}: check the robot config's "
                         f"`description`") from None
    except yaml.YAMLError:
        raise RobotError(f"description {path} is not valid YAML: fix its syntax") from None
    except UnicodeDecodeError:
        raise RobotError(f"description {path} is not UTF-8 text: give a YAML file") from None
    if not isinstance(data, dict):
        raise RobotError(f"description {path} must hold a mapping of keys")
    known = [f.name for f in dataclasses.fields(DescriptionConfig)]
    unknown = sorted(map(str, set(data) - set(known)))
    if unknown:
        raise RobotError(f"description {path}: unknown key '{unknown[0]}'; "
                         f"known keys: {', '.join(known)}")
    try:
        grippers = data.get("grippers") or {}
        if not isinstance(grippers, dict) or not all(isinstance(g, dict) for g in
                                                     grippers.values()):
            raise ValueError("grippers must map each backend to {unit, closed, open}")
        data["grippers"] = {name: GripperMapConfig(**g) for name, g in grippers.items()}
        return AlohaDescription(DescriptionConfig(**data), path.parent)
    except (TypeError, ValueError) as e:
        raise RobotError(f"description {path}: {str(e).removeprefix('description: ')}") from None


@lru_cache(maxsize=1)
def _default() -> AlohaDescription:
    return _load(DEFAULT_YAML)
