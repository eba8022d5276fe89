"""A checker of the LeRobot dataset v3.0 layout, read from LeRobot's specification
(`datasets/utils.py`, `lerobot_dataset.py`), written apart from our exporter so the two
do not share a mistake. `problems(root)` lists what is wrong; empty means it conforms."""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np
import pyarrow.parquet as pq

INDEX = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64",
         "index": "int64", "task_index": "int64"}
INFO_KEYS = ("codebase_version", "robot_type", "total_episodes", "total_frames", "total_tasks",
             "chunks_size", "data_files_size_in_mb", "video_files_size_in_mb", "fps", "splits",
             "data_path", "video_path", "features")
STATS = ("min", "max", "mean", "std", "count")


def problems(root: Path) -> list[str]:
    info = json.loads((root / "meta/info.json").read_text())
    out = [f"info.json lacks {k}" for k in INFO_KEYS if k not in info]
    if out:
        return out
    if info["codebase_version"] != "v3.0":
        out.append(f"codebase_version {info['codebase_version']}")
    feats = info["features"]
    for k, dtype in INDEX.items():
        if feats.get(k, {}).get("dtype") != dtype or feats[k].get("shape") != [1]:
            out.append(f"feature {k} is not {dtype}[1]")
    for k, f in feats.items():
        if not {"dtype", "shape", "names"} <= set(f):
            out.append(f"feature {k} lacks dtype/shape/names")
    episodes = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    tasks = pq.read_table(root / "meta/tasks.parquet").to_pandas()
    rows = _data(root, info, feats, episodes, tasks, out)
    out += _videos(root, info, feats, episodes)
    stats = json.loads((root / "meta/stats.json").read_text())
    for k in feats:
        if k not in stats or not set(STATS) <= set(stats[k]):
            out.append(f"stats.json lacks {k}'s {STATS}")
    if info["total_frames"] != rows or info["total_episodes"] != len(episodes):
        out.append("info.json totals differ from the data")
    return out


def _data(root, info, feats, episodes, tasks, out) -> int:
    tables = {}
    for ep in episodes:
        rel = info["data_path"].format(chunk_index=ep["data/chunk_index"],
                                       file_index=ep["data/file_index"])
        tables.setdefault(rel, pq.read_table(root / rel))
    total = 0
    for rel, t in tables.items():
        total += t.num_rows
        plain = {k for k, f in feats.items() if f["dtype"] != "video"}
        if set(t.column_names) != plain:
            out.append(f"{rel} columns {sorted(t.column_names)} are not {sorted(plain)}")
            continue
        for k in plain:
            a = np.asarray(t[k].to_pylist(), dtype=feats[k]["dtype"])
            want = (t.num_rows, *([] if feats[k]["shape"] == [1] else feats[k]["shape"]))
            if a.shape != tuple(want):
                out.append(f"{rel}: {k} rows are {a.shape[1:]}, feature says {feats[k]['shape']}")
    for ep in episodes:
        rel = info["data_path"].format(chunk_index=ep["data/chunk_index"],
                                       file_index=ep["data/file_index"])
        d = tables[rel].to_pydict()
        idx = np.asarray(d["index"])
        mine = np.flatnonzero(np.asarray(d["episode_index"]) == ep["episode_index"])
        lo, hi = ep["dataset_from_index"], ep["dataset_to_index"]
        if not np.array_equal(idx[mine], np.arange(lo, hi)) or hi - lo != ep["length"]:
            out.append(f"episode {ep['episode_index']}: rows are not index {lo}..{hi - 1}")
        fi = np.asarray(d["frame_index"])[mine]
        if not np.array_equal(fi, np.arange(len(mine))):
            out.append(f"episode {ep['episode_index']}: frame_index is not 0..{len(mine) - 1}")
        ts = np.asarray(d["timestamp"])[mine]
        if not np.allclose(ts, fi / info["fps"], atol=1e-4):
            out.append(f"episode {ep['episode_index']}: timestamp is not frame_index / fps")
        for ti in set(np.asarray(d["task_index"])[mine].tolist()):
            if ti not in tasks["task_index"].tolist():
                out.append(f"episode {ep['episode_index']}: task_index {ti} not in tasks")
            elif tasks.index[tasks["task_index"] == ti][0] not in ep["tasks"]:
                out.append(f"episode {ep['episode_index']}: tasks differ from tasks.parquet")
    return total


def _videos(root, info, feats, episodes) -> list[str]:
    out = []
    for key, f in feats.items():
        if f["dtype"] != "video":
            continue
        files: dict[str, list] = {}
        for ep in episodes:
            rel = info["video_path"].format(video_key=key,
                                            chunk_index=ep[f"videos/{key}/chunk_index"],
                                            file_index=ep[f"videos/{key}/file_index"])
            files.setdefault(rel, []).append(ep)
        for rel, eps in files.items():
            with av.open(str(root / rel)) as c:
                frames = [(float(fr.pts * fr.time_base), fr.to_ndarray(format="rgb24").shape)
                          for fr in c.decode(video=0)]
            times = np.asarray([t for t, _ in frames])
            if any(s != tuple(f["shape"]) for _, s in frames):
                out.append(f"{rel}: frames are not {f['shape']}")
            if len(frames) != sum(ep["length"] for ep in eps):
                out.append(f"{rel}: {len(frames)} frames, its episodes have "
                           f"{sum(ep['length'] for ep in eps)} rows")
            for ep in eps:
                a, b = ep[f"videos/{key}/from_timestamp"], ep[f"videos/{key}/to_timestamp"]
                n = int(((times >= a - 1e-4) & (times < b - 1e-4)).sum())
                if n != ep["length"]:
                    out.append(f"{rel}: episode {ep['episode_index']} has {n} frames in "
                               f"[{a}, {b}), {ep['length']} rows")
    return out
