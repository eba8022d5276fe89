"""The demonstration dataset: a documented, versioned on-disk format.

    DIR/dataset.json                 format, version, task, cameras, image_size, fps, ...,
                                     scene (the twin scene's digest), scene_set
    DIR/episodes/s<seed>/meta.json   written last: an episode without it is incomplete; its
                                     `scene` is the episode's scene draw (lights, table,
                                     camera offsets), dataset.json's `scene_set` the set;
                                     `code_revision` the commit that made it (from
                                     2026-12-22; older episodes have none)
    DIR/failed/s<seed>.json          a seed whose episode failed and was not kept: its score,
                                     subgoals, the commit and the run config's digest
                                     (a resumed `stack demos` with both the same skips
                                     it: the same seed gives the same episode)
    DIR/episodes/s<seed>/<name>.npy  one array per stream, memory-mappable:
        frame_step int32  [F]                    the control step of each stored frame
        rgb        uint8  [F, n_cams, S, S, 3]   what the policy would see (letterboxed)
        depth      uint16 [F, n_cams, S, S]      millimetres, training noise model, 0 = none
        state      float32 [F, 14]               measured joints (rad, gripper [0,1])
        action     float32 [T, 14]               the command sent at every step (after the executor)
        target     float32 [T, 14]               the expert's blended target (before limits)

With `perturb` > 0 (`stack demos --perturb`) the arms were pushed off the path after the
executor: `state` and the frames show the drifted arm, `action` and `target` stay clean.

Frames are kept every `stride` control steps (`dataset.json`), actions at every step.
Training reads `action[k : k + H + 1]` as the chunk for the frame at step k, so a
dataset trains without re-rendering. Version 1; a loader refuses other versions.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stack.errors import UserError
from stack.runtime.observation import letterbox
from stack.runtime.step import StepRecord, StepSubscriber
from stack.runtime.summary import write_json_atomic

FORMAT = "core-vla-stack/demos"
VERSION = 1
STREAMS = ("frame_step", "rgb", "depth", "state", "action", "target")


@dataclass
class DatasetInfo:
    format: str
    version: int
    task: str
    prompt: str
    cameras: list[str]
    image_size: int
    fps: float
    depth_noise: str
    robot: str
    stride: int
    perturb: float = 0.0  # rad, std of the DART offset on the arms' commands (stack.data.perturb)
    # The twin scene's fingerprint (twin.World.scene_digest): a dataset only grows with
    # episodes of the same scene. "" in datasets written before it was recorded.
    scene: str = ""
    # The scene variation set the episodes drew from (configs/scenes.yaml); each episode's
    # draw is in its meta.json `scene`. Datasets written before variation are all "none".
    scene_set: str = "none"

    @staticmethod
    def read(root: Path) -> DatasetInfo:
        path = Path(root) / "dataset.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise UserError(
                f"{root} is not a demo dataset (no dataset.json): run `stack demos`"
            ) from None
        except (OSError, json.JSONDecodeError) as e:
            raise UserError(
                f"{path} is unreadable ({e}): regenerate it with `stack demos`"
            ) from None
        except UnicodeDecodeError:
            raise UserError(f"{path} is not UTF-8 text: regenerate it with `stack demos`") from None
        if not isinstance(data, dict):
            raise UserError(
                f"{path} is not a JSON object of dataset fields: regenerate it with `stack demos`"
            )
        if data.get("format") != FORMAT or data.get("version") != VERSION:
            raise UserError(
                f"{path}: format {data.get('format')} v{data.get('version')} is not "
                f"{FORMAT} v{VERSION}: regenerate the dataset with this version's `stack demos`"
            )
        try:
            return DatasetInfo(**data)
        except TypeError as e:
            raise UserError(f"{path}: {e}: regenerate it with `stack demos`") from None

    def write(self, root: Path) -> None:
        write_json_atomic(Path(root) / "dataset.json", asdict(self))


def episode_dir(root: Path, seed: int) -> Path:
    return Path(root) / "episodes" / f"s{seed:06d}"


def failure_path(root: Path, seed: int) -> Path:
    return Path(root) / "failed" / f"s{seed:06d}.json"


def failure(root: Path, seed: int) -> dict[str, Any] | None:
    """The record of this seed's failed episode, if there is one (unreadable: none)."""
    try:
        record = json.loads(failure_path(root, seed).read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def complete_episodes(root: Path) -> list[Path]:
    eps = Path(root) / "episodes"
    return sorted(p for p in eps.glob("s*") if (p / "meta.json").exists()) if eps.is_dir() else []


def load_episode(path: Path, mmap: bool = True) -> dict[str, Any]:
    mode = "r" if mmap else None
    out: dict[str, Any] = {k: np.load(path / f"{k}.npy", mmap_mode=mode) for k in STREAMS}
    out["meta"] = json.loads((path / "meta.json").read_text())
    return out


def write_episode(path: Path, streams: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """One episode's streams and meta.json at `path`, whole or not at all."""
    tmp = path.with_name(path.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for k in STREAMS:
        np.save(tmp / f"{k}.npy", streams[k])
    write_json_atomic(tmp / "meta.json", meta)
    shutil.rmtree(path, ignore_errors=True)
    tmp.rename(path)  # the episode appears whole or not at all


class DemoWriter(StepSubscriber):
    """Collects one episode's frames at the policy's resolution and writes them at the end."""

    def __init__(
        self,
        root: Path,
        seed: int,
        cameras: list[str],
        image_size: int,
        stride: int = 1,
        keep_failed: bool = False,
        keep: Callable[[dict[str, Any]], bool] | None = None,
        code_revision: str | None = None,
    ) -> None:
        """`keep(summary)`, where given, decides whether the episode is written (a
        teleoperator throws one away); else a success, or any episode with `keep_failed`.
        `code_revision`: the commit that made the episode (a dataset made over several
        sessions may hold several; training records which)."""
        self.dir = episode_dir(root, seed)
        self.seed, self.cameras, self.size = seed, cameras, image_size
        self.stride, self.keep_failed, self.keep = stride, keep_failed, keep
        self.code_revision = code_revision
        self.frames: dict[str, list[np.ndarray]] = {k: [] for k in STREAMS}
        self.kept = False

    def on_step(self, rec: StepRecord) -> None:
        self.frames["action"].append(rec.q_command.astype(np.float32))
        self.frames["target"].append(rec.q_policy.astype(np.float32))
        if rec.step % self.stride:
            return
        rgb, depth = [], []
        for cam in self.cameras:
            f = rec.obs.cams[cam]
            rgb.append(letterbox(f.rgb, self.size))
            d = f.depth if f.depth is not None else np.zeros(f.rgb.shape[:2], np.float32)
            d = letterbox(np.nan_to_num(d, nan=0.0, posinf=0.0, neginf=0.0), self.size, depth=True)
            depth.append(np.clip(np.round(d * 1000.0), 0, 65535).astype(np.uint16))
        self.frames["rgb"].append(np.stack(rgb))
        self.frames["depth"].append(np.stack(depth))
        self.frames["state"].append(rec.q_measured.astype(np.float32))
        self.frames["frame_step"].append(np.int32(rec.step))

    def finish(self, summary: dict[str, Any]) -> None:
        wanted = (self.keep(summary) if self.keep is not None
                  else summary["success"] or self.keep_failed)
        if not wanted:
            return
        streams = {k: np.stack(frames) for k, frames in self.frames.items()}
        meta = {k: summary[k] for k in ("seed", "success", "score", "subgoals", "steps", "scene")}
        if self.code_revision is not None:
            meta["code_revision"] = self.code_revision
        write_episode(self.dir, streams, meta)
        self.kept = True
