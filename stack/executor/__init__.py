"""The executor: chunk scheduling, blending, mink limits, ruckig smoothing, command guard."""

from stack.executor.config import ExecutorConfig, load_executor_config
from stack.executor.executor import JOINT_NAMES, ExecStep, Executor
from stack.executor.schedule import ChunkSchedule, LatencyModel

__all__ = [
    "JOINT_NAMES",
    "ChunkSchedule",
    "ExecStep",
    "Executor",
    "ExecutorConfig",
    "LatencyModel",
    "load_executor_config",
]
