"""`stack data import LEROBOT OUT`: a LeRobot v3 dataset as a `stack demos` dataset, so
the demos' tools (training, `stack demos` resuming a folder of the same scene) take it."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from stack.data.dataset import episode_dir, write_episode
from stack.data.lerobot.reader import read_lerobot
from stack.errors import UserError


@dataclass
class ImportReport:
    out: Path
    episodes: int
    frames: int
    image_size: int


def import_lerobot(src: Path, out: Path, image_size: int | None = None) -> ImportReport:
    if out.exists():
        raise UserError(f"{out} already exists: pick another OUT or delete it")
    source = read_lerobot(src, image_size)  # all of it checked before anything is written
    seeds = [ep["meta"]["seed"] for ep in source.episodes]
    if len(set(seeds)) != len(seeds):
        raise UserError(f"{src}: episodes share seeds {sorted(seeds)}: they cannot be told apart")
    tmp = out.with_name(out.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        source.info.write(tmp)
        for ep in source.episodes:
            write_episode(episode_dir(tmp, ep["meta"]["seed"]), ep, ep["meta"])
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    tmp.rename(out)
    frames = sum(len(ep["frame_step"]) for ep in source.episodes)
    return ImportReport(out, len(source.episodes), frames, source.info.image_size)
