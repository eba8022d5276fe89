"""A LeRobot v3.0 dataset read as demonstrations: the streams `stack.data.dataset`
stores, per episode, so training (`stack train --data lerobot:PATH`) and `stack data
import` take a LeRobot dataset as they take `stack demos` output.

Our own exports come back exactly (lossless video): frames, every control step's command
and target (`control.*`), seeds and the dataset's provenance. Other datasets: each row is
a frame and its `action` the command (stride 1), frames letterboxed to the policy's size,
no depth unless `observation.depth.<cam>` is there, the episode's task as its prompt.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from stack.data.dataset import FORMAT, VERSION, DatasetInfo
from stack.data.lerobot import layout as L
from stack.data.lerobot.arrow import to_numpy
from stack.data.lerobot.video import FrameCursor
from stack.errors import UserError
from stack.runtime.observation import letterbox

IMAGES, DEPTH = "observation.images.", "observation.depth."


@dataclass
class LeRobotSource:
    root: Path
    info: DatasetInfo
    # per episode: the demos' streams (frame_step, rgb, depth, state, action, target),
    # "meta" (seed, success, score, subgoals, steps, scene) and "prompt"
    episodes: list[dict[str, Any]] = field(default_factory=list)


def _fail(root: Path, what: str) -> UserError:
    return UserError(f"{root} is not a readable LeRobot v3 dataset: {what}")


def read_info(root: Path) -> dict:
    try:
        doc = json.loads((root / L.INFO).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise _fail(root, f"no {L.INFO} (give the dataset's root folder)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise _fail(root, f"{L.INFO} is unreadable ({e})") from None
    version = str(doc.get("codebase_version", "")) if isinstance(doc, dict) else ""
    if not version.startswith("v3."):
        raise _fail(root, f"codebase_version '{version}' (convert it to v3.0 with LeRobot's "
                    "convert_dataset_v21_to_v30 first)")
    for key in ("fps", "features", "data_path", "video_path"):
        if key not in doc:
            raise _fail(root, f"{L.INFO} has no '{key}'")
    return doc


def _table(root: Path, rel: str) -> pa.Table:
    try:
        return pq.read_table(root / rel)
    except (OSError, pa.ArrowException) as e:
        raise _fail(root, f"{rel} is unreadable ({e})") from None


def _episodes_meta(root: Path) -> list[dict]:
    files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise _fail(root, "no meta/episodes/chunk-*/file-*.parquet")
    rows = [r for f in files for r in _table(root, str(f.relative_to(root))).to_pylist()]
    return sorted(rows, key=lambda r: r["episode_index"])


def _tasks(root: Path) -> dict[int, str]:
    t = _table(root, L.TASKS)
    names = next((c for c in ("task", "__index_level_0__") if c in t.column_names), None)
    if names is None or "task_index" not in t.column_names:
        raise _fail(root, f"{L.TASKS} has no task strings and task_index")
    return dict(zip(t["task_index"].to_pylist(), t[names].to_pylist(), strict=True))


def _info(root: Path, doc: dict, cameras: list[str], size: int) -> DatasetInfo:
    prov = doc.get(L.PROVENANCE)
    if isinstance(prov, dict):  # one of ours: the demos' dataset.json as it was
        try:
            info = DatasetInfo(**prov)
        except TypeError as e:
            raise _fail(root, f"its {L.PROVENANCE} record is damaged ({e})") from None
        info.cameras, info.image_size = cameras, size
        return info
    return DatasetInfo(FORMAT, VERSION, root.name, "", cameras, size, float(doc["fps"]),
                       "none", str(doc.get("robot_type") or "unknown"), 1)


def read_lerobot(root: str | Path, image_size: int | None = None) -> LeRobotSource:
    """Every episode of the dataset at `root`; frames letterboxed to `image_size`
    (None: as stored, which must then be square)."""
    root = Path(root)
    doc = read_info(root)
    feats = doc["features"]
    cameras = [c for k in feats if (c := L.camera_of(k, IMAGES)) and feats[k]["dtype"] == "video"]
    if not cameras or L.STATE not in feats or L.ACTION not in feats:
        raise _fail(root, f"it needs video features {IMAGES}<camera>, {L.STATE} and {L.ACTION}")
    h, w = feats[L.image_key(cameras[0])]["shape"][:2]
    if image_size is None and h != w:
        raise UserError(f"{root} stores {h}x{w} frames: pass --image-size N to letterbox them")
    size = image_size or int(h)
    info = _info(root, doc, cameras, size)
    tasks = _tasks(root)
    source = LeRobotSource(root, info)
    cursors: dict[Path, FrameCursor] = {}
    tables: dict[Path, pa.Table] = {}
    try:
        for ep in _episodes_meta(root):
            source.episodes.append(_episode(root, doc, info, ep, tasks, cursors, tables))
    finally:
        for c in cursors.values():
            c.close()
    if not source.episodes:
        raise _fail(root, "it holds no episode")
    info.prompt = info.prompt or source.episodes[0]["prompt"]
    return source


def _rows(root: Path, doc: dict, ep: dict, tables: dict[Path, pa.Table]) -> pa.Table:
    rel = doc["data_path"].format(chunk_index=ep["data/chunk_index"],
                                  file_index=ep["data/file_index"])
    if root / rel not in tables:
        tables.clear()  # one data file at a time in memory
        tables[root / rel] = _table(root, rel)
    t = tables[root / rel]
    mask = pc.equal(t["episode_index"], ep["episode_index"])
    return t.filter(mask)


def _episode(root: Path, doc: dict, info: DatasetInfo, ep: dict, tasks: dict[int, str],
             cursors: dict[Path, FrameCursor], tables: dict[Path, pa.Table]) -> dict[str, Any]:
    e, feats = ep["episode_index"], doc["features"]
    rows = _rows(root, doc, ep, tables)
    F = rows.num_rows
    if F == 0 or ep["length"] != F:
        raise _fail(root, f"episode {e} has {F} rows, its metadata says {ep['length']}")

    def col(key: str) -> np.ndarray:
        try:
            return to_numpy(rows[key], feats[key]["shape"], feats[key]["dtype"])
        except (KeyError, ValueError) as err:
            raise _fail(root, f"episode {e}: column {key}: {err}") from None

    out: dict[str, Any] = {"state": col(L.STATE).astype(np.float32)}
    steps = int(ep.get("control_steps") or F * info.stride)
    for stream, key in (("action", L.CONTROL_ACTION), ("target", L.CONTROL_TARGET)):
        if key in feats:
            out[stream] = col(key).reshape(-1, col(key).shape[-1])[:steps].astype(np.float32)
        else:
            out[stream] = col(L.ACTION).astype(np.float32)
    out["frame_step"] = (np.arange(F) * info.stride).astype(np.int32)
    stamps = col("timestamp").astype(np.float64)
    out["rgb"] = np.stack([_frames(root, doc, ep, c, stamps, info.image_size, cursors)
                           for c in info.cameras], axis=1)
    out["depth"] = np.stack([_depth(col, feats, c, F, info.image_size) for c in info.cameras],
                            axis=1)
    task_index = int(col("task_index")[0])
    out["prompt"] = tasks.get(task_index) or (ep.get("tasks") or [""])[0]
    out["meta"] = {"seed": int(ep.get("seed", e)), "success": bool(ep.get("success", True)),
                   "score": float(ep.get("score", 100.0)),
                   "subgoals": json.loads(ep.get("subgoals") or "{}"), "steps": steps,
                   "scene": json.loads(ep.get("scene") or "null")}  # the twin's scene draw
    if ep.get("code_revision"):  # the commit that made it, where the episode says
        out["meta"]["code_revision"] = str(ep["code_revision"])
    return out


def _frames(root: Path, doc: dict, ep: dict, cam: str, stamps: np.ndarray, size: int,
            cursors: dict[Path, FrameCursor]) -> np.ndarray:
    key = L.image_key(cam)
    path = root / doc["video_path"].format(video_key=key,
                                           chunk_index=ep[f"videos/{key}/chunk_index"],
                                           file_index=ep[f"videos/{key}/file_index"])
    if path not in cursors:
        if not path.is_file():
            raise _fail(root, f"episode {ep['episode_index']}: no video {path.relative_to(root)}")
        cursors[path] = FrameCursor(path)
    start = float(ep[f"videos/{key}/from_timestamp"])
    got = cursors[path].take(start + stamps[0], start + stamps[-1] + 0.5 / float(doc["fps"]))
    if len(got) != len(stamps) or not np.allclose([t for t, _ in got], start + stamps, atol=1e-3):
        raise _fail(root, f"episode {ep['episode_index']}: {path.relative_to(root)} has "
                    f"{len(got)} frames at its rows' timestamps, the rows are {len(stamps)}")
    return np.stack([letterbox(f, size) for _, f in got])


def _depth(col, feats: dict, cam: str, F: int, size: int) -> np.ndarray:
    key = L.depth_key(cam)
    if key not in feats:
        return np.zeros((F, size, size), np.uint16)
    d = col(key).astype(np.uint16)
    return np.stack([letterbox(x, size, depth=True) for x in d])
