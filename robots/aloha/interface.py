"""The hardware interface every ALOHA backend implements (twin and real).

Units follow DESIGN.md section 4: a 14-vector of joint positions, arm joints in
radians, grippers normalized to [0, 1] (0 closed, 1 open). Each backend documents its
own mapping from that normalized value to its hardware unit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:  # for the faces' types only: the description loads the URDF stack
    from robots.aloha.description import AlohaDescription


@dataclass
class CameraFrame:
    """One camera's newest frames as read. `None` means no frame arrived (dropout)."""

    rgb: np.ndarray | None  # uint8 H x W x 3
    rgb_stamp: float  # capture time of `rgb`, robot clock (s); NaN when rgb is None
    depth: np.ndarray | None = None  # float32 H x W, metres; 0 or NaN = no reading
    depth_stamp: float = float("nan")


@dataclass
class Observation:
    stamp: float  # time of the joint reading, robot clock (s)
    qpos: np.ndarray  # float64[14], joint-vector convention
    qvel: np.ndarray  # float64[14]
    cams: dict[str, CameraFrame] = field(default_factory=dict)

    def policy_input(self, prompt: str, with_depth: bool = True) -> dict:
        """The observation dict a policy takes (DESIGN.md section 4)."""
        images = {c: f.rgb for c, f in self.cams.items() if f.rgb is not None}
        depth = (
            {c: f.depth for c, f in self.cams.items() if f.depth is not None} if with_depth else {}
        )
        return {
            "images": images,
            "depth": depth,
            "state": self.qpos.astype(np.float32),
            "prompt": prompt,
        }


@dataclass
class LinkHealth:
    connected: bool
    last_reply_age_s: float  # seconds since the backend last heard from the hardware
    detail: str = ""


class Score(Protocol):
    """A twin task's rubric at one moment (twin.tasks.base.TaskScore)."""

    score: float  # 0..100
    subgoals: dict[str, bool]
    success: bool  # full score
    measures: dict[str, float]  # what the rubric last measured, so a failure says why


class TwinRobot(Protocol):
    """What only the twin has: its own clock, ground truth, a scorer, a scripted expert and
    a sensor layer that camera faults plug into."""

    def advance(self, dt: float) -> None:
        """Step the simulation one control period (the twin waits for the loop)."""

    def score(self) -> Score: ...

    def ground_truth(self) -> dict[str, np.ndarray]: ...

    def add_fault(self, injector: Any) -> None:
        """A camera fault injector (stack/faults/camera.py) for every frame read from now on."""


class Robot(Protocol):
    """What the stack needs from an ALOHA, whatever is behind it."""

    @property
    def description(self) -> AlohaDescription: ...

    @property
    def twin(self) -> TwinRobot | None:
        """The twin's extras; None on hardware. A capability, not a guess: the loop steps the
        twin through it and keeps the wall clock without it."""

    def connect(self) -> None: ...

    def close(self) -> None: ...

    def read(self) -> Observation: ...

    def command(self, q: np.ndarray) -> None:
        """Send 14 joint-position targets (already limited and guarded by the stack)."""

    def hold(self) -> None:
        """Hold the present position (used by safe hold and e-stop)."""

    def link(self) -> LinkHealth: ...

    def now(self) -> float:
        """The robot clock (s): simulated time in the twin, monotonic wall time on hardware."""

    def kinematics_model(self) -> Any:
        """The arms' MuJoCo model (mujoco.MjModel) for the executor's IK and collision limits."""

    def scripted_policy(self) -> Any:
        """The twin's expert with the policy face; hardware refuses with a RobotError."""
