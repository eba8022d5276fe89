"""The hardware interface every ALOHA backend implements (twin and real).

Units follow DESIGN.md section 4: a 14-vector of joint positions, arm joints in
radians, grippers normalized to [0, 1] (0 closed, 1 open). Each backend documents its
own mapping from that normalized value to its hardware unit.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:  # for the faces' types only: the description loads the URDF stack
    from robots.aloha.description import AlohaDescription


Pixels = Callable[[], np.ndarray]  # a frame whose pixels are made on first use (the twin)
FrameSource = np.ndarray | Pixels | None


class CameraFrame:
    """One camera's newest frames as read. `None` means no frame arrived (dropout).

    A backend may hand a frame's pixels as a `Pixels` callable (the twin draws only what
    is used): `rgb`/`depth` make them on first access and keep them; `arrived(stream)`
    says whether a frame came without making it, `made(stream)` whether its pixels exist
    already; `source(stream)` gives either form, for a reader that decides itself whether
    it needs the pixels (the monitors)."""

    __slots__ = ("_rgb", "rgb_stamp", "_depth", "depth_stamp")

    def __init__(
        self,
        rgb: FrameSource,
        rgb_stamp: float,
        depth: FrameSource = None,
        depth_stamp: float = float("nan"),
    ) -> None:
        self._rgb, self.rgb_stamp = rgb, rgb_stamp  # rgb: uint8 H x W x 3
        self._depth, self.depth_stamp = depth, depth_stamp  # float32 H x W m; 0/NaN = none

    @property
    def rgb(self) -> np.ndarray | None:
        if callable(self._rgb):
            self._rgb = self._rgb()
        return self._rgb

    @rgb.setter
    def rgb(self, frame: FrameSource) -> None:
        self._rgb = frame

    @property
    def depth(self) -> np.ndarray | None:
        if callable(self._depth):
            self._depth = self._depth()
        return self._depth

    @depth.setter
    def depth(self, frame: FrameSource) -> None:
        self._depth = frame

    def arrived(self, stream: str) -> bool:
        return self.source(stream) is not None

    def made(self, stream: str) -> bool:
        """Whether the frame's pixels exist already (reading it costs nothing); False for
        a frame still to be drawn, and for none."""
        f = self.source(stream)
        return f is not None and not callable(f)

    def source(self, stream: str) -> FrameSource:
        if stream not in ("rgb", "depth"):
            raise ValueError(f"camera stream {stream!r}: use rgb or depth")
        return self._rgb if stream == "rgb" else self._depth

    def replace(self, **changes: Any) -> CameraFrame:
        """A copy with some fields changed (rgb, rgb_stamp, depth, depth_stamp)."""
        kw = {
            "rgb": self._rgb,
            "rgb_stamp": self.rgb_stamp,
            "depth": self._depth,
            "depth_stamp": self.depth_stamp,
        } | changes
        return CameraFrame(**kw)

    def __repr__(self) -> str:
        def what(f: FrameSource) -> str:
            return "None" if f is None else "pixels" if callable(f) else f"{f.shape}"

        return (
            f"CameraFrame(rgb={what(self._rgb)} @ {self.rgb_stamp}, "
            f"depth={what(self._depth)} @ {self.depth_stamp})"
        )


@dataclass
class Observation:
    stamp: float  # time of the joint reading, robot clock (s)
    qpos: np.ndarray  # float64[14], joint-vector convention
    qvel: np.ndarray  # float64[14]
    cams: dict[str, CameraFrame] = field(default_factory=dict)

    def policy_input(
        self,
        prompt: str,
        with_depth: bool = True,
        cameras: Sequence[str] | None = None,
        depth_cams: Sequence[str] | None = None,
    ) -> dict:
        """The observation dict a policy takes (DESIGN.md section 4): the frames of
        `cameras` (default all) and, with depth, the depth of `depth_cams` (default the
        same); only these frames' pixels are made."""
        rgb_from = (
            self.cams if cameras is None else {c: self.cams[c] for c in cameras if c in self.cams}
        )
        d_from = (
            rgb_from
            if depth_cams is None
            else {c: self.cams[c] for c in depth_cams if c in self.cams}
        )
        images = {c: f.rgb for c, f in rgb_from.items() if f.arrived("rgb")}
        depth = {c: f.depth for c, f in d_from.items() if f.arrived("depth")} if with_depth else {}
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

    def variation(self) -> dict[str, float | str]:
        """What the episode's reset drew (positions, sizes, colours, names) for summary.json."""

    def scene(self) -> dict[str, Any]:
        """This episode's scene draw (lights, table, camera offsets; twin/variation.py):
        `{"set": name, ...}`, what summary.json and the dataset record."""

    def add_fault(self, injector: Any) -> None:
        """A camera fault injector (stack/faults/camera.py) for every frame read from now on."""

    def plan_frames(self, due: Callable[[float, Mapping[str, float]], Collection[str]] | None
                    ) -> bool:
        """With the cameras on their own thread (the wall clock): `due(stamp, coming)`
        names the cameras the loop will read at a capture stamped `stamp` (`coming`:
        {cam: stamp} of captures on their way with that camera drawn), the ones drawn
        beside it; None: every camera. True when there is that thread; without it nothing changes
        (reads draw)."""

    def camera_stats(self) -> dict[str, int]:
        """The camera thread's counts (captures, planned, drawn beside, dropped, drawn by a
        reader) since the episode began; {} without the thread."""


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
