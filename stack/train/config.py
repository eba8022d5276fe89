"""The training recipe: one dataclass, loaded strictly from `configs/train/<name>.yaml`.

Defaults are the paper's appendix (Tables "implementation and reproducibility
details"): AdamW, warmup then cosine to a minimum LR, clip 1.0, weight decay 1e-8,
action model LR 1e-4, VLM/interface LR 1e-5 and base LR 2.5e-5. The routing-loss
weights (0.01 / 0.01) and the modality-dropout rate (0.2) belong to the model and live
in the policy config; `policy_overrides` changes them (or any size) for one run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import torch

from stack import config as stack_config


@dataclass
class TrainConfig:
    policy: str = "core_tiny"  # a policy config name (configs/policies) or YAML path
    policy_overrides: dict[str, Any] = field(default_factory=dict)
    # "random": a seeded fresh model; otherwise a dense checkpoint directory, converted to
    # the CoRE config above (the paper's recipe: dense first, then CoRE with depth).
    init: str = "random"
    steps: int = 10_000
    batch: int = 32  # the effective batch, split over torchrun processes
    lr_action: float = 1e-4  # the Action DiT
    lr_backbone: float = 1e-5  # the vision-language backbone ("VLM/interface")
    lr_base: float = 2.5e-5  # everything else (the depth projector)
    # a pretrained image encoder being fine-tuned learns at this times lr_backbone
    encoder_lr_scale: float = 0.1
    weight_decay: float = 1e-8
    warmup_steps: int = 500
    schedule: Literal["cosine", "constant"] = "cosine"
    min_lr: float = 1e-6  # the cosine's floor, for every group
    clip: float = 1.0  # max gradient norm; 0 turns clipping off
    betas: tuple[float, float] = (0.9, 0.999)
    ema: float = 0.0  # EMA decay of the weights (e.g. 0.999, reached after a warmup); 0 = off
    action_stream: Literal["action", "target"] = "action"  # what the chunk is read from
    augment_shift: int = 0  # random shift of every camera frame by up to N pixels; 0 = off
    # Appearance (stack/train/augment.py): colour jitter of the RGB the policy sees, drawn
    # per sample (all its cameras alike), and square random resized crops per camera,
    # depth cropped with its RGB. All 0 = off.
    jitter_brightness: float = 0.0  # brightness factor in [1 - b, 1 + b]
    jitter_contrast: float = 0.0  # contrast factor in [1 - c, 1 + c]
    jitter_saturation: float = 0.0  # saturation factor in [1 - s, 1 + s]
    jitter_hue: float = 0.0  # hue rotation in [-h, h] turns of the colour wheel (h <= 0.5)
    crop_scale: float = 1.0  # crops keep a share in [crop_scale, 1] of the frame's area; 1 = off
    state_noise: float = 0.0  # std of Gaussian noise on the state input (rad); 0 = off
    sensor_holes: float = 0.0  # share of samples given the depth camera's holes; 0 = off
    sensor_px: int = 224  # the depth camera's frame size, where its holes are drawn
    creep_speed: float = 0.0  # rad/s: commands creeping slower are cut from the chunks; 0 = off
    # How a batch is shared among the --data datasets (stack/train/mix.py): 1 = one
    # permutation over all frames (shares follow frame counts); p < 1 = fixed slots per
    # batch in proportion to frames ** p, at least one each (0.5: square root; 0: equal).
    mix_power: float = 1.0
    seed: int = 0
    device: str = "auto"  # auto | cpu | cuda | cuda:N
    threads: int = 0  # torch intra-op threads on CPU; 0 = torch's default
    checkpoint_every: int = 1000
    keep_checkpoints: int = 3  # older step checkpoints are deleted (the final one stays)
    log_every: int = 10
    val_episodes: int = 0  # hold the last N episodes out and log their loss
    val_every: int = 500
    val_batches: int = 4  # fixed batches (samples, noise, flow times) for a comparable curve
    rerun: bool = True  # also log the scalars to OUT/train.rrd (`stack review` opens it)

    def __post_init__(self) -> None:
        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise ValueError(msg)

        # First: inf passes the range checks below and NaN fails them with a misleading
        # message; either one trains the weights into NaN.
        for f in fields(self):
            v = getattr(self, f.name)
            nums = v if isinstance(v, tuple) else (v,)
            finite = all(math.isfinite(x) for x in nums if isinstance(x, float))
            need(finite, f"{f.name} must be a finite number, got {v}")
        need(self.steps >= 1, "steps must be >= 1")
        need(self.batch >= 1, "batch must be >= 1")
        for name in ("lr_action", "lr_backbone", "lr_base"):
            need(getattr(self, name) >= 0.0, f"{name} must be >= 0")
        need(self.min_lr >= 0.0, "min_lr must be >= 0")
        need(self.weight_decay >= 0.0, "weight_decay must be >= 0")
        need(self.warmup_steps >= 0, "warmup_steps must be >= 0")
        need(self.clip >= 0.0, "clip must be >= 0 (0 = off)")
        need(all(0.0 <= b < 1.0 for b in self.betas), "betas must lie in [0, 1)")
        need(0.0 <= self.ema < 1.0, "ema must be in [0, 1) (0 = off)")
        need(self.checkpoint_every >= 1, "checkpoint_every must be >= 1")
        need(self.keep_checkpoints >= 1, "keep_checkpoints must be >= 1")
        need(self.log_every >= 1, "log_every must be >= 1")
        need(self.threads >= 0, "threads must be >= 0")
        need(self.augment_shift >= 0, "augment_shift must be >= 0 (pixels; 0 = off)")
        need(self.encoder_lr_scale >= 0.0, "encoder_lr_scale must be >= 0")
        for name in ("jitter_brightness", "jitter_contrast", "jitter_saturation"):
            need(0.0 <= getattr(self, name) < 1.0, f"{name} must be in [0, 1) (0 = off)")
        need(0.0 <= self.jitter_hue <= 0.5, "jitter_hue must be in [0, 0.5] turns (0 = off)")
        need(0.0 < self.crop_scale <= 1.0, "crop_scale must be in (0, 1] (1 = off)")
        need(self.state_noise >= 0.0, "state_noise must be >= 0 (rad; 0 = off)")
        need(0.0 <= self.sensor_holes <= 1.0, "sensor_holes must be a share in [0, 1]")
        need(self.creep_speed >= 0.0, "creep_speed must be >= 0 (rad/s; 0 = off)")
        need(self.sensor_px >= 8, "sensor_px must be >= 8 (the depth camera's frame size)")
        need(0.0 <= self.mix_power <= 1.0,
             "mix_power must be in [0, 1] (1 = by frames, 0.5 = square root, 0 = equal shares)")
        need(self.val_episodes >= 0, "val_episodes must be >= 0")
        need(
            self.val_every >= 1 and self.val_batches >= 1, "val_every and val_batches must be >= 1"
        )
        need(
            _is_device(self.device),
            f"device must be auto, cpu, cuda or cuda:N (N >= 0), not {self.device!r}",
        )


def _is_device(name: str) -> bool:
    """auto, or a CPU or CUDA device string that torch parses ('cuda:-1' and 'cudaX' do not)."""
    if name == "auto":
        return True
    try:
        dev = torch.device(name)
    except RuntimeError:
        return False
    return dev.type == "cuda" or (dev.type == "cpu" and dev.index is None)


def load_train_config(name: str, overrides: list[str] = ()) -> tuple[TrainConfig, Path]:
    """`configs/train/<name>.yaml` (or a YAML path) with `--set key=value` overrides."""
    path = stack_config.named_config("train", name)
    return stack_config.load(TrainConfig, path, list(overrides)), path
