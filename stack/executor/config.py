"""The executor's settings (configs/executor.yaml), loaded strictly by stack.config."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from stack import config as cfgio
from stack.paths import configs_dir

Strategy = Literal["open_loop", "temporal_ensemble", "rtc"]


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")


def _fraction(name: str, value: float) -> None:
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        raise ValueError(f"{name} must be in (0, 1], got {value!r}")


@dataclass
class RtcConfig:
    """Real-time chunking (Black, Galliker, Levine 2025): prefix weights and guidance cap."""

    schedule: Literal["exp", "linear", "hard"] = "exp"  # soft decay between frozen and free
    max_guidance_weight: float = 5.0  # the paper's beta: caps the guidance weight per step

    def __post_init__(self) -> None:
        _positive("rtc.max_guidance_weight", self.max_guidance_weight)


@dataclass
class LatencyConfig:
    """Inference delay on simulated time; with --realtime the measured delay is used instead."""

    seconds: float | Literal["auto"] = 0.1  # or "auto": median of warm-up policy calls
    jitter_s: float = 0.0  # extra delay drawn uniformly in [0, jitter_s], seeded
    warmup_calls: int = 3  # "auto": calls to time (the first, cold one is discarded)

    def __post_init__(self) -> None:
        if self.seconds != "auto" and not (math.isfinite(self.seconds) and self.seconds >= 0):
            raise ValueError(f"latency.seconds must be >= 0 or 'auto', got {self.seconds!r}")
        if not (math.isfinite(self.jitter_s) and self.jitter_s >= 0):
            raise ValueError(f"latency.jitter_s must be >= 0, got {self.jitter_s!r}")
        if self.warmup_calls < 1:
            raise ValueError(f"latency.warmup_calls must be >= 1, got {self.warmup_calls}")


@dataclass
class CollisionConfig:
    enabled: bool = True
    # Which pairs to keep apart; groups: left_arm, right_arm, table.
    pairs: list[tuple[str, str]] = field(
        default_factory=lambda: [
            ("left_arm", "right_arm"),
            ("left_arm", "table"),
            ("right_arm", "table"),
        ]
    )
    table_geoms: list[str] = field(default_factory=lambda: ["table"])
    min_distance: float = 0.03  # m, the margin the arms keep from each other
    table_min_distance: float = 0.001  # m, from the table (fold grasps: tips 2 mm above it)
    # m: a pair's constraint switches on inside this distance; it must exceed the margin
    # plus the most a pair can close in one step (one arm with every joint at full speed:
    # ~7 cm), else a pair can jump from unwatched to inside the margin
    detection_distance: float = 0.10
    table_detection_distance: float = 0.08
    gain: float = 0.5  # fraction of the remaining gap that may close per step

    def __post_init__(self) -> None:
        groups = {"left_arm", "right_arm", "table"}
        for a, b in self.pairs:
            if a not in groups or b not in groups or a == b:
                raise ValueError(
                    f"collision pair ({a}, {b}) is not valid: use two different groups of "
                    "left_arm, right_arm, table"
                )
        for dmin, det in (
            ("min_distance", "detection_distance"),
            ("table_min_distance", "table_detection_distance"),
        ):
            if not (0 <= getattr(self, dmin) < getattr(self, det)):
                raise ValueError(f"collision needs 0 <= {dmin} < {det}")
        _fraction("collision.gain", self.gain)


@dataclass
class EndEffectorConfig:
    """mode: ee — a frame task per gripper; actions are [x y z rx ry rz gripper] per arm."""

    frames: tuple[str, str] = ("left/gripper_link", "right/gripper_link")  # body-name suffixes
    position_cost: float = 1.0
    orientation_cost: float = 0.5
    posture_cost: float = 1e-3  # keeps the redundant/unreachable directions quiet


@dataclass
class LimitsConfig:
    """The mink filter: one differential-IK step per control step, solved with daqp."""

    posture_cost: float = 1.0
    damping: float = 1e-6
    range_margin: float = 0.02  # rad kept inside each arm joint's range
    range_gain: float = 0.5  # fraction of the distance to a range bound that may close per step
    velocity_scale: float = 0.95  # of the description's vmax
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    ee: EndEffectorConfig = field(default_factory=EndEffectorConfig)

    def __post_init__(self) -> None:
        _positive("limits.posture_cost", self.posture_cost)
        _fraction("limits.range_gain", self.range_gain)
        _fraction("limits.velocity_scale", self.velocity_scale)
        if not (math.isfinite(self.range_margin) and self.range_margin >= 0):
            raise ValueError(f"limits.range_margin must be >= 0, got {self.range_margin!r}")


@dataclass
class SmoothingConfig:
    """ruckig's limits as fractions of the description's vmax, amax, jmax."""

    velocity_scale: float = 0.9
    acceleration_scale: float = 1.0
    jerk_scale: float = 1.0

    def __post_init__(self) -> None:
        _fraction("smoothing.velocity_scale", self.velocity_scale)
        _fraction("smoothing.acceleration_scale", self.acceleration_scale)
        _fraction("smoothing.jerk_scale", self.jerk_scale)


@dataclass
class GuardConfig:
    """The last check before command(): tolerances over the description's limits."""

    range_tolerance: float = 1e-6  # rad (normalized units for grippers)
    rate_tolerance: float = 0.02  # fraction over vmax and amax still accepted
    check_acceleration: bool = True

    def __post_init__(self) -> None:
        if not (0 <= self.range_tolerance < 0.1):
            raise ValueError("guard.range_tolerance must be in [0, 0.1)")
        if not (0 <= self.rate_tolerance < 1):
            raise ValueError("guard.rate_tolerance must be in [0, 1)")


@dataclass
class ExecutorConfig:
    strategy: Strategy = "rtc"
    mode: Literal["joint", "ee"] = "joint"
    # Steps between chunk requests (open loop: steps executed per chunk); "auto": half
    # the policy's chunk, RTC's execution horizon (a policy trained on 1-s chunks that
    # is re-asked every 0.16 s keeps postponing what it plans for the chunk's end).
    replan: int | Literal["auto"] = "auto"
    min_remaining: int = 2  # also ask when fewer steps than this are left in the newest chunk
    ensemble_decay: float = 0.01  # ACT's m in w_i = exp(-m i), i = 0 the oldest chunk
    rtc: RtcConfig = field(default_factory=RtcConfig)
    latency: LatencyConfig = field(default_factory=LatencyConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    smoothing: SmoothingConfig = field(default_factory=SmoothingConfig)
    guard: GuardConfig = field(default_factory=GuardConfig)

    def __post_init__(self) -> None:
        if self.replan != "auto" and not (type(self.replan) is int and self.replan >= 1):
            raise ValueError(f"replan must be 'auto' or >= 1 step, got {self.replan!r}")
        if self.min_remaining < 0:
            raise ValueError(f"min_remaining must be >= 0, got {self.min_remaining}")
        if not math.isfinite(self.ensemble_decay):
            raise ValueError("ensemble_decay must be a finite number")

    def replan_steps(self, chunk_rows: int | None) -> int:
        """`replan` in steps; "auto" needs the rows of the policy's chunks (H + 1)."""
        if self.replan != "auto":
            return self.replan
        if chunk_rows is None or chunk_rows < 1:
            raise ValueError("replan 'auto' needs the policy's chunk length: pass chunk_rows")
        return max(1, chunk_rows // 2)


def load_executor_config(overrides: list[str] = (), path=None) -> ExecutorConfig:
    """configs/executor.yaml (or `path`) with `--set` overrides, e.g. `strategy=open_loop`."""
    return cfgio.load(ExecutorConfig, path or configs_dir() / "executor.yaml", list(overrides))
