"""A tiny, well-formed demo dataset (written by stack.data.dataset's own writer) and helpers.

Episodes are synthetic but coherent: a bright square drifts across each camera image
as the joints sweep along a smooth path, and the commands lead the measured joints, so
there is something to learn in a few dozen steps.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from robots.aloha.interface import CameraFrame, Observation
from stack.commands.train import add_arguments
from stack.data.dataset import FORMAT, VERSION, DatasetInfo, DemoWriter
from stack.runtime.step import StepRecord

CAMERAS = ["cam_high", "cam_left_wrist", "cam_right_wrist"]
SIZE = 32
STEPS = 24  # control steps per episode
STRIDE = 2
HOME = np.array((0.0, -0.96, 1.16, 0.0, -0.3, 0.0, 0.5) * 2)

# A small model of the shipped config's shape (seconds per step, not minutes).
SMALL = {
    "image_size": SIZE,
    "patch_size": 16,
    "depth_patch": 16,
    "vl_dim": 32,
    "vl_layers": 1,
    "vl_heads": 2,
    "dit_dim": 32,
    "dit_heads": 2,
    "ffn_hidden": 64,
    "dit_layers": 3,
    "core_layers": [0, 2],
    "num_queries": 3,
    "horizon": 6,
    "max_text_tokens": 8,
}


def joints(seed: int, step: int) -> np.ndarray:
    phase = 0.3 * seed + step / STEPS
    q = HOME + 0.2 * np.sin(2 * np.pi * phase + np.arange(14))
    q[[6, 13]] = 0.5 + 0.4 * np.sin(2 * np.pi * phase)
    return q


def frame(q: np.ndarray, cam: int) -> tuple[np.ndarray, np.ndarray]:
    rgb = np.full((SIZE, SIZE, 3), 40, np.uint8)
    x = int((q[cam] - HOME[cam] + 0.25) / 0.5 * (SIZE - 8))
    rgb[10:18, max(0, x) : max(0, x) + 8] = (230, 200, 60)
    depth = np.full((SIZE, SIZE), 0.8, np.float32)
    depth[10:18, max(0, x) : max(0, x) + 8] = 0.6
    depth[0, 0] = np.nan  # a hole, as cameras have
    return rgb, depth


def write_dataset(root: Path, seeds: range, prompt: str = "fold the cloth") -> Path:
    info = DatasetInfo(
        FORMAT, VERSION, "fold", prompt, CAMERAS, SIZE, 50.0, "pseudo", "aloha_twin", STRIDE
    )
    root.mkdir(parents=True, exist_ok=True)
    info.write(root)
    for seed in seeds:
        # half the episodes say which commit made them, as a dataset grown over sessions
        w = DemoWriter(root, seed, CAMERAS, SIZE, stride=STRIDE,
                       code_revision="c0ffee" if seed % 2 else None)
        for k in range(STEPS):
            q = joints(seed, k)
            cams = {}
            for i, c in enumerate(CAMERAS):
                rgb, depth = frame(q, i)
                cams[c] = CameraFrame(rgb, k * 0.02, depth, k * 0.02)
            obs = Observation(k * 0.02, q, np.zeros(14), cams)
            cmd = joints(seed, k + 1)
            w.on_step(StepRecord(k, k * 0.02, obs, q, cmd, cmd, cmd, 1))
        w.finish({"seed": seed, "success": True, "score": 100.0, "subgoals": {}, "steps": STEPS,
                  "scene": {"set": "none"}})
    return root


def write_config(path: Path, **over) -> Path:
    cfg = {
        "policy": "core_tiny",
        "policy_overrides": dict(SMALL),
        "steps": 6,
        "batch": 4,
        "lr_action": 1e-3,
        "lr_backbone": 1e-3,
        "lr_base": 1e-3,
        "warmup_steps": 2,
        "min_lr": 1e-5,
        "ema": 0.0,
        "seed": 0,
        "device": "cpu",
        "threads": 1,
        "checkpoint_every": 3,
        "log_every": 1,
    }
    overrides = over.pop("policy_overrides", {})
    cfg.update(over)
    cfg["policy_overrides"].update(overrides)
    path.write_text(yaml.safe_dump(cfg))
    return path


def args(data, config, out, *sets: str, resume: bool = False) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    data = data if isinstance(data, list) else [data]
    argv = [x for d in data for x in ("--data", str(d))]
    argv += ["--config", str(config), "--out", str(out), "--no-progress"]
    argv += [x for s in sets for x in ("--set", s)]
    return p.parse_args(argv + (["--resume"] if resume else []))


@pytest.fixture(scope="session")
def dataset(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("demos") / "fold", range(100, 104))


@pytest.fixture(autouse=True)
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)  # the shared machine is loaded: avoid spin-wait stalls
    yield
    torch.set_num_threads(before)
