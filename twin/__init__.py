"""The MuJoCo digital twin of the ALOHA: scenes, cameras, depth noise, tasks, experts, scoring.

Knows MuJoCo (and mink for the experts' IK) and nothing else of the project. See README.md.
"""

from .render import CameraRenderer, RenderConfig
from .scene import (
    CAMERAS,
    GRIPPER_CLOSED,
    GRIPPER_OPEN,
    HOME_Q14,
    JOINT_NAMES,
    arms_model,
    arms_model_xml,
    arms_spec,
    build_spec,
)
from .tasks import Expert, Task, TaskScore, make_task
from .tasks import names as task_names
from .world import World, make_world

__all__ = [
    "CAMERAS",
    "GRIPPER_CLOSED",
    "GRIPPER_OPEN",
    "HOME_Q14",
    "JOINT_NAMES",
    "CameraRenderer",
    "Expert",
    "RenderConfig",
    "Task",
    "TaskScore",
    "World",
    "arms_model",
    "arms_model_xml",
    "arms_spec",
    "build_spec",
    "make_task",
    "make_world",
    "task_names",
]
