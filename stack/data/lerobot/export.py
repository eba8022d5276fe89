"""`stack data export --format lerobot DIR OUT`: a demos dataset (stack/data/dataset.py)
as a LeRobot v3.0 dataset (layout.py).

One row per stored frame, at fps = control rate / stride. `action` is the command sent at
the frame's step; `control.action` and `control.target` hold the commands and expert
targets of all `stride` control steps the frame spans (the last frame's repeat the final
step past the episode's end; the episode's `control_steps` says where it ended), so the
chunks training reads at the control rate survive the trip. Episodes fill a data file and
one video per camera until the data file reaches its size; then the next file begins.
The dataset appears whole at OUT or not at all.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from stack.data.dataset import DatasetInfo, complete_episodes, load_episode
from stack.data.lerobot import layout as L
from stack.data.lerobot import stats as S
from stack.data.lerobot.arrow import column, tasks_table
from stack.data.lerobot.video import CODECS, VideoWriter, video_info
from stack.errors import UserError
from stack.runtime.summary import write_json_atomic


@dataclass
class ExportReport:
    out: Path
    episodes: int
    frames: int
    data_files: int
    fps: int
    codec: str


def frame_rate(info: DatasetInfo) -> int:
    fps = info.fps / info.stride
    if abs(fps - round(fps)) > 1e-9:
        raise UserError(
            f"frames every {info.stride} steps at {info.fps:g} Hz are {fps:.3f} fps, and "
            "LeRobot needs whole frames per second: record with a --stride that divides "
            f"{info.fps:g}"
        )
    return round(fps)


def export_lerobot(src: Path, out: Path, codec: str = "lossless",
                   file_mb: float = L.DATA_FILE_MB) -> ExportReport:
    if codec not in CODECS:
        raise UserError(f"codec '{codec}' is not one of {', '.join(CODECS)}")
    info = DatasetInfo.read(src)
    paths = complete_episodes(src)
    if not paths:
        raise UserError(f"{src} holds no complete episode: run `stack demos --out {src}` first")
    fps = frame_rate(info)
    if out.exists():
        raise UserError(f"{out} already exists: pick another OUT or delete it")
    tmp = out.with_name(out.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        report = _write(info, paths, tmp, fps, codec, file_mb)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    tmp.rename(out)  # whole or not at all
    report.out = out
    return report


def _write(info: DatasetInfo, paths: list[Path], root: Path, fps: int, codec: str,
           file_mb: float) -> ExportReport:
    episodes = [_checked(p, info) for p in paths]
    per_frame = len(info.cameras) * info.image_size**2 * 2 + 14 * 4 * (2 + 2 * info.stride) + 40
    groups = _groups([len(e["frame_step"]) for e in episodes], per_frame, file_mb * 1e6)
    rows: list[dict[str, Any]] = []
    totals: dict[str, list[np.ndarray]] = {}
    index = 0
    for n, group in enumerate(groups):
        tables = []
        with _Videos(root, n, info, fps, codec) as videos:
            for e in group:
                cols = _columns(episodes[e], info, e, index, fps)
                tables.append(pa.table({k: column(v) for k, v in cols.items()}))
                offset = videos.add(episodes[e]["rgb"])
                ep_stats = _stat_inputs(cols, episodes[e]["rgb"], info.cameras)
                for k, v in ep_stats.items():
                    totals.setdefault(k, []).append(v)
                rows.append(_episode_row(episodes[e], info, e, n, index, offset, fps, ep_stats))
                index += len(cols["index"])
        chunk, file = L.chunk_file(n)
        path = root / L.DATA_PATH.format(chunk_index=chunk, file_index=file)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.concat_tables(tables), path)
    _write_meta(root, info, rows, totals, fps, codec, file_mb, index)
    return ExportReport(root, len(rows), index, len(groups), fps, codec)


def _checked(path: Path, info: DatasetInfo) -> dict[str, Any]:
    raw = load_episode(path)
    steps = np.asarray(raw["frame_step"])
    if not np.array_equal(steps, np.arange(len(steps)) * info.stride) or len(steps) == 0:
        raise UserError(
            f"episode {path}: frames are not every {info.stride} steps from step 0: "
            "delete it and re-run `stack demos` with the same --out (it resumes)"
        )
    return raw


def _groups(frames: list[int], per_frame: int, limit: float) -> list[list[int]]:
    """Episodes in files: the next episode starts a new file once this one is full."""
    groups: list[list[int]] = [[]]
    size = 0.0
    for e, n in enumerate(frames):
        if groups[-1] and size >= limit:
            groups.append([])
            size = 0.0
        groups[-1].append(e)
        size += n * per_frame
    return groups


def _columns(raw: dict, info: DatasetInfo, e: int, first: int, fps: int) -> dict[str, np.ndarray]:
    steps = np.asarray(raw["frame_step"])
    F, last = len(steps), len(raw["action"]) - 1
    span = np.minimum(steps[:, None] + np.arange(info.stride), last)  # [F, stride]
    cols: dict[str, np.ndarray] = {
        L.depth_key(c): np.asarray(raw["depth"][:, j]) for j, c in enumerate(info.cameras)
    }
    cols[L.STATE] = np.asarray(raw["state"], np.float32)
    cols[L.ACTION] = np.asarray(raw["action"][steps], np.float32)
    cols[L.CONTROL_ACTION] = np.asarray(raw["action"], np.float32)[span]
    cols[L.CONTROL_TARGET] = np.asarray(raw["target"], np.float32)[span]
    cols["timestamp"] = (np.arange(F) / fps).astype(np.float32)
    cols["frame_index"] = np.arange(F, dtype=np.int64)
    cols["episode_index"] = np.full(F, e, np.int64)
    cols["index"] = np.arange(first, first + F, dtype=np.int64)
    cols["task_index"] = np.zeros(F, np.int64)
    return cols


def _stat_inputs(cols: dict, rgb: np.ndarray, cameras: list[str]) -> dict[str, np.ndarray]:
    """What each feature's statistics are computed over (images and depth sampled)."""
    pick = S.sample(len(rgb))
    out = {k: (v[pick] if k.startswith("observation.depth.") else v) for k, v in cols.items()}
    out.update({L.image_key(c): np.asarray(rgb[pick, j]) for j, c in enumerate(cameras)})
    return out


def _stats_of(inputs: dict[str, np.ndarray]) -> dict[str, dict]:
    out = {}
    for k, v in inputs.items():
        if k.startswith("observation.images."):
            out[k] = S.image_stats(v)
        elif k.startswith("observation.depth."):
            out[k] = S.depth_stats(v)
        else:
            out[k] = S.vector_stats(v)
    return out


def _episode_row(raw: dict, info: DatasetInfo, e: int, n: int, first: int, offset: int,
                 fps: int, stat_inputs: dict) -> dict[str, Any]:
    F = len(raw["frame_step"])
    chunk, file = L.chunk_file(n)
    row: dict[str, Any] = {
        "episode_index": e,
        "tasks": [info.prompt],
        "length": F,
        "data/chunk_index": chunk,
        "data/file_index": file,
        "dataset_from_index": first,
        "dataset_to_index": first + F,
    }
    for cam in info.cameras:
        key = L.image_key(cam)
        row[f"videos/{key}/chunk_index"] = chunk
        row[f"videos/{key}/file_index"] = file
        row[f"videos/{key}/from_timestamp"] = offset / fps
        row[f"videos/{key}/to_timestamp"] = (offset + F) / fps
    row["meta/episodes/chunk_index"], row["meta/episodes/file_index"] = 0, 0
    meta = raw["meta"]
    row.update(seed=int(meta["seed"]), success=bool(meta["success"]),
               score=float(meta["score"]), subgoals=json.dumps(meta.get("subgoals", {})),
               scene=json.dumps(meta.get("scene")), control_steps=len(raw["action"]),
               code_revision=str(meta.get("code_revision", "")))  # "": not recorded
    for k, st in _stats_of(stat_inputs).items():
        row.update({f"stats/{k}/{name}": v for name, v in st.items()})
    return row


class _Videos:
    """One file per camera for a group of episodes; `add` returns the frames before."""

    def __init__(self, root: Path, n: int, info: DatasetInfo, fps: int, codec: str) -> None:
        chunk, file = L.chunk_file(n)
        self.writers = [
            VideoWriter(root / L.VIDEO_PATH.format(video_key=L.image_key(c), chunk_index=chunk,
                                                   file_index=file), fps, info.image_size, codec)
            for c in info.cameras
        ]

    def __enter__(self) -> _Videos:
        return self

    def add(self, rgb: np.ndarray) -> int:
        offset = self.writers[0].frames
        for j, w in enumerate(self.writers):
            w.add(rgb[:, j])
        return offset

    def __exit__(self, *exc: object) -> None:
        for w in self.writers:
            w.close()


def _write_meta(root: Path, info: DatasetInfo, rows: list[dict], totals: dict, fps: int,
                codec: str, file_mb: float, frames: int) -> None:
    (root / "meta").mkdir(exist_ok=True)
    path = root / L.EPISODES.format(chunk_index=0, file_index=0)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows), path)
    pq.write_table(tasks_table([info.prompt]), root / L.TASKS)
    stats = _stats_of({k: np.concatenate(v) for k, v in totals.items()})
    write_json_atomic(root / L.STATS, stats)
    first = root / L.VIDEO_PATH.format(video_key=L.image_key(info.cameras[0]), chunk_index=0,
                                       file_index=0)
    video = video_info(first)
    feats = L.features(info.cameras, info.image_size, info.stride, fps, video)
    doc = L.info_json(feats, fps, len(rows), frames, 1, info.robot, asdict(info), file_mb,
                      L.VIDEO_FILE_MB)
    (root / L.INFO).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
