"""One episode's faults, handed out to the boundary where each happens (DESIGN.md s. 7).

Camera faults go to the sensor layer, which applies them to each frame as it is read
(stack/faults/camera.py); policy faults to a wrapper with the policy's face, link and
joint faults to a wrapper with the robot's face (stack/faults/wrappers.py). The
monitors are never told about them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from stack.faults.camera import injector
from stack.faults.grammar import CAMERAS, parse_faults
from stack.faults.wrappers import FaultyPolicy, FaultyRobot


class FaultPlan:
    """Parsed faults of one episode, handed out to the boundary where each happens."""

    def __init__(self, specs: Sequence[str], seed: int = 0,
                 cameras: Sequence[str] = CAMERAS) -> None:
        self.faults = parse_faults(specs, cameras)
        self.seed = seed

    def __bool__(self) -> bool:
        return bool(self.faults)

    def camera_injectors(self) -> list[Any]:
        """For the sensor layer (twin/sensors.py `add_fault`, the real camera reader)."""
        return [injector(f, (self.seed, i)) for i, f in enumerate(self.faults)
                if f.domain in ("rgb", "depth")]

    def wrap_policy(self, policy: Any, clock: Callable[[], float], realtime: bool = False) -> Any:
        mine = [f for f in self.faults if f.domain == "policy"]
        return FaultyPolicy(policy, mine, clock, realtime) if mine else policy

    def wrap_robot(self, robot: Any, with_cameras: bool = False) -> Any:
        """Link and joint faults; camera faults too when the backend has no sensor hook."""
        mine = [f for f in self.faults if f.domain in ("link", "joints")]
        cams = self.camera_injectors() if with_cameras else []
        return FaultyRobot(robot, mine, cams) if mine or cams else robot
