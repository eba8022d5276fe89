"""The LeRobot dataset v3.0 layout (LeRobot's `datasets/utils.py` spells the same paths)
and the ALOHA features our demonstrations map to.

    meta/info.json                              codebase_version, fps, features, path templates
    meta/stats.json                             per feature: min, max, mean, std, count, q01..q99
    meta/tasks.parquet                          task (the prompt, pandas index) -> task_index
    meta/episodes/chunk-000/file-000.parquet    one row per episode: length, row and video offsets
    data/chunk-CCC/file-FFF.parquet             one row per frame, several episodes per file
    videos/<key>/chunk-CCC/file-FFF.mp4         one video per camera, several episodes per file
"""

from __future__ import annotations

from robots.aloha.description import JOINT_NAMES

CODEBASE_VERSION = "v3.0"
CHUNK_FILE = "chunk-{chunk_index:03d}/file-{file_index:03d}"
INFO = "meta/info.json"
STATS = "meta/stats.json"
TASKS = "meta/tasks.parquet"
EPISODES = "meta/episodes/" + CHUNK_FILE + ".parquet"
DATA_PATH = "data/" + CHUNK_FILE + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE + ".mp4"
CHUNKS_SIZE = 1000  # files per chunk folder
DATA_FILE_MB = 100  # LeRobot's defaults: a new file past this size
VIDEO_FILE_MB = 200

STATE = "observation.state"
ACTION = "action"
# Ours: the commands and expert targets of every control step a frame spans (`stride` of
# them): frames are kept every `stride` steps, chunks are read at the control rate.
CONTROL_ACTION = "control.action"
CONTROL_TARGET = "control.target"
INDEX_FEATURES = ("timestamp", "frame_index", "episode_index", "index", "task_index")
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
# Our provenance (the demos' dataset.json less what the features say), a key LeRobot ignores.
PROVENANCE = "core_vla_stack"


def image_key(cam: str) -> str:
    return f"observation.images.{cam}"


def depth_key(cam: str) -> str:
    return f"observation.depth.{cam}"


def camera_of(key: str, prefix: str) -> str | None:
    return key[len(prefix) :] if key.startswith(prefix) else None


def features(cameras: list[str], size: int, stride: int, fps: int, video: dict) -> dict:
    """info.json's `features`: the ALOHA names, depth as its own uint16 feature (mm)."""
    joints = list(JOINT_NAMES)
    out: dict[str, dict] = {}
    for cam in cameras:
        out[image_key(cam)] = {
            "dtype": "video",
            "shape": [size, size, 3],
            "names": ["height", "width", "channels"],
            "info": {**video, "video.height": size, "video.width": size, "video.fps": fps},
        }
    for cam in cameras:
        out[depth_key(cam)] = {
            "dtype": "uint16",
            "shape": [size, size],
            "names": ["height", "width"],
            "info": {"unit": "mm", "no_reading": 0},
        }
    out[STATE] = {"dtype": "float32", "shape": [len(joints)], "names": joints}
    out[ACTION] = {"dtype": "float32", "shape": [len(joints)], "names": joints}
    for key in (CONTROL_ACTION, CONTROL_TARGET):
        out[key] = {"dtype": "float32", "shape": [stride, len(joints)], "names": ["step", "joint"]}
    out["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for key in INDEX_FEATURES[1:]:
        out[key] = {"dtype": "int64", "shape": [1], "names": None}
    return out


def info_json(features_: dict, fps: int, episodes: int, frames: int, tasks: int, robot: str,
              provenance: dict, data_mb: float, video_mb: float) -> dict:
    return {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot,
        "total_episodes": episodes,
        "total_frames": frames,
        "total_tasks": tasks,
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": data_mb,
        "video_files_size_in_mb": video_mb,
        "fps": fps,
        "splits": {"train": f"0:{episodes}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH,
        "features": features_,
        PROVENANCE: provenance,
    }


def chunk_file(n: int) -> tuple[int, int]:
    """The n-th file of a kind -> (chunk_index, file_index)."""
    return n // CHUNKS_SIZE, n % CHUNKS_SIZE
