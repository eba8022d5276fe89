"""The robot section of a run config: configs/robots/<name>.yaml (aloha_twin, aloha_real).

One dataclass for both backends: `backend` picks which, and only that backend's section is
used. The stack loads it strictly (`stack.setup.robots.load_robot_config`: unknown keys
and wrong types are one clear error); the robot layer only defines and checks it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from robots.aloha.description import CAMERAS


def _positive(value: float, name: str) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")


@dataclass
class CameraConfig:
    width: int = 224
    height: int = 224
    rate_hz: float = 30.0  # frames per second of each camera (ALOHA's cameras run at 30)
    depth: bool = True
    # The twin's cameras draw on their own thread, beside the loop (twin/sensors.py): the
    # wall clock's way (--realtime sets it), not simulated time's (that draws what is read).
    own_thread: bool = False

    def __post_init__(self) -> None:
        _positive(self.rate_hz, "camera.rate_hz")
        for name in ("width", "height"):  # what the twin's renderer can make
            v = getattr(self, name)
            if not 8 <= v <= 1280:
                raise ValueError(f"camera.{name} must be between 8 and 1280 pixels, got {v!r}")


@dataclass
class DepthNoiseConfig:
    model: Literal["clean", "camera", "pseudo"] = "camera"
    params: dict[str, float] = field(default_factory=dict)  # the twin's DepthNoise fields


@dataclass
class TwinConfig:
    physics_dt: float = 0.005  # s; the control period must be a multiple of it
    sleep: bool = True  # still objects leave the physics until touched (MuJoCo's sleep)
    camera: CameraConfig = field(default_factory=CameraConfig)
    depth_noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    scripted_horizon: int = 16  # the scripted policy's chunk: horizon + 1 steps
    # The scene variation set drawn at each reset (configs/scenes.yaml: none, train, eval).
    scene: str = "none"

    def __post_init__(self) -> None:
        _positive(self.physics_dt, "twin.physics_dt")
        if self.scripted_horizon < 1:
            raise ValueError("twin.scripted_horizon must be at least 1")


@dataclass
class GripperCalibration:
    closed: float
    open: float

    def __post_init__(self) -> None:
        # The stack's gripper value is (native - closed) / (open - closed): equal ends divide
        # by zero and every gripper reading becomes NaN or Inf.
        span = self.open - self.closed
        if not (math.isfinite(span) and abs(span) >= 1e-9):
            raise ValueError(
                "gripper closed and open must be two different finite motor positions, "
                f"got closed={self.closed!r}, open={self.open!r}"
            )


@dataclass
class RealConfig:
    driver: str = ""  # "package.module:ClassName" of a Driver adapter (robots/aloha/driver.py)
    device: str = ""  # what that driver opens: a serial port, a ROS namespace, an address
    driver_args: dict[str, Any] = field(default_factory=dict)  # passed to the driver
    open_timeout_s: float = 10.0  # connect(): the driver must open within this
    reply_timeout_s: float = 0.05  # one boundary call; later is a missed reply, never a hang
    link_timeout_s: float = 0.2  # no joint reply for this long: the link is lost
    max_step_slack: float = 1.5  # a command moves at most slack x vmax x period per step
    gripper: GripperCalibration | None = None  # this robot's gripper; None = the description's
    # the cameras' frame rate where the config knows it (the emulated robot writes it): the
    # staleness monitors then take it; None: safety's rgb.period_s says it
    camera_hz: float | None = None

    def __post_init__(self) -> None:
        for name in ("open_timeout_s", "reply_timeout_s", "link_timeout_s", "max_step_slack"):
            _positive(getattr(self, name), f"real.{name}")
        if self.camera_hz is not None:
            _positive(self.camera_hz, "real.camera_hz")


@dataclass
class RobotConfig:
    backend: Literal["twin", "real"]
    control_hz: float = 50.0
    cameras: list[str] = field(default_factory=lambda: list(CAMERAS))
    description: str = ""  # a description YAML; "" = robots/aloha/description.yaml
    twin: TwinConfig = field(default_factory=TwinConfig)
    real: RealConfig = field(default_factory=RealConfig)

    def __post_init__(self) -> None:
        _positive(self.control_hz, "control_hz")
        unknown = [c for c in self.cameras if c not in CAMERAS]
        if unknown:
            raise ValueError(f"unknown camera {unknown[0]!r}: use some of {', '.join(CAMERAS)}")

    @property
    def camera_period_s(self) -> float | None:
        """The cameras' frame period where this config sets it (the twin's camera clock,
        `real.camera_hz`); None otherwise, where safety's `rgb.period_s` says it."""
        if self.backend == "twin":
            return 1.0 / self.twin.camera.rate_hz
        hz = self.real.camera_hz
        return None if hz is None else 1.0 / hz

