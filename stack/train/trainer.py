"""The training loop: batches in, AdamW steps, metrics and checkpoints out.

Every random choice hangs off the config's seed and the step: which samples step s
trains on (`BatchOrder`, or per dataset `MixedOrder`, stack/train/mix.py), and the
generator that `CoreVLA.loss` draws modality dropout, noise and flow times from (seeded
by seed, step and rank). So a run is deterministic
for a seed on CPU, and a resumed run continues exactly as the uninterrupted one would.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.optim.swa_utils import AveragedModel

import policy
from policy import efficientnet
from stack import config as stack_config
from stack.data.digest import dataset_digest
from stack.errors import UserError
from stack.recorder.provenance import code_revision
from stack.runtime.progress import bar
from stack.train import state as ckpt
from stack.train.augment import (
    color_jitter,
    random_crop,
    random_shift,
    sensor_holes,
    state_noise,
)
from stack.train.config import TrainConfig
from stack.train.data import LEROBOT, BatchOrder, DemoData
from stack.train.distributed import Place, setup
from stack.train.metrics import METRICS, MetricsLog
from stack.train.mix import MixedOrder, batch_order
from stack.train.optim import make_optimizer, set_lr

# Keys that may change between a run and its resume (they do not change what is learned).
RESUMABLE_CHANGES = (
    "steps",
    "checkpoint_every",
    "keep_checkpoints",
    "log_every",
    "rerun",
    "device",
    "threads",
)


class LossModule(nn.Module):
    """DDP syncs gradients through forward(): the policy's loss, as a forward."""

    def __init__(self, model: policy.CoreVLA) -> None:
        super().__init__()
        self.model = model

    def forward(self, batch: dict, generator: torch.Generator) -> tuple[torch.Tensor, dict]:
        return self.model.loss(batch, generator)


def policy_config(cfg: TrainConfig) -> policy.PolicyConfig:
    try:
        return policy.load_config(cfg.policy, cfg.policy_overrides)
    except policy.PolicyError as e:
        raise UserError(str(e)) from None


def build_model(
    cfg: TrainConfig, pcfg: policy.PolicyConfig, data_stats: dict
) -> tuple[policy.CoreVLA, dict, dict | None]:
    """-> (model, stats, lineage). A random init takes the data's stats; a checkpoint keeps
    its own, and `lineage` says what that checkpoint was (for the new one's metadata)."""
    if cfg.init == "random":
        model = policy.build(pcfg, seed=cfg.seed)
        model.set_stats(data_stats)
        return model, data_stats, None
    try:
        src, src_meta = policy.load_checkpoint(cfg.init)
        if src.cfg.dense and not pcfg.dense:  # the paper's recipe: convert, then train on
            model = policy.dense_to_core(src, pcfg, seed=cfg.seed)
            model.set_stats(src.stats())
        elif src.cfg == pcfg:  # continue training (fine-tuning) the same architecture
            model = src
        else:
            raise UserError(
                f"init checkpoint {cfg.init} is a {'dense' if src.cfg.dense else 'CoRE'} "
                f"'{src.cfg.name}' model that cannot start '{pcfg.name}': init from a dense "
                "checkpoint of the same sizes, or from one with this exact config"
            )
    except policy.PolicyError as e:
        raise UserError(f"init: {e}") from None
    return model, src.stats(), init_lineage(cfg.init, src_meta)


def init_lineage(path: str, meta: dict) -> dict:
    """An init checkpoint's provenance: where it was, how it was trained, on what (and,
    nested, its own init), so a fine-tuned checkpoint carries its whole recipe."""
    keep = ("command", "step", "elapsed_s", "device", "data", "data_sources", "data_mix",
            "train_config", "policy_config", "code_revisions", "init_from")
    return {"path": str(path), **{k: meta[k] for k in keep if k in meta}}


def ema_update(decay: float):
    """EMA with the usual warmup: decay min(decay, (1 + n) / (10 + n)) after n updates, so
    a short run's average is not still mostly its random init."""

    def update(avg: list[torch.Tensor], cur: list[torch.Tensor], n: torch.Tensor) -> None:
        d = min(decay, (1.0 + float(n)) / (10.0 + float(n)))
        pairs = [(a, c) for a, c in zip(avg, cur, strict=True) if a.is_floating_point()]
        if pairs:
            torch._foreach_lerp_([a for a, _ in pairs], [c for _, c in pairs], 1.0 - d)
        for a, c in zip(avg, cur, strict=True):
            if not a.is_floating_point():  # index buffers: the present value
                a.copy_(c)

    return update


def noise_generator(seed: int, step: int, rank: int, device: torch.device) -> torch.Generator:
    s = int(np.random.SeedSequence([seed, step, rank]).generate_state(1)[0])
    return torch.Generator(device=device).manual_seed(s)


def _to(batch: dict, device: torch.device) -> dict:
    def move(v: Any) -> Any:
        if isinstance(v, torch.Tensor):
            return v.to(device, non_blocking=True)
        if isinstance(v, dict):
            return {k: move(x) for k, x in v.items()}
        return v

    return move(batch)


def _check_resume(doc: dict, cfg: TrainConfig, data: list[dict], sources: list[dict],
                  path: Path) -> None:
    old, new = doc.get("train_config", {}), stack_config.to_dict(cfg)
    # A key added since that run was saved trained at its default (they all start off).
    default = stack_config.to_dict(TrainConfig())
    diff = [k for k in new if k not in RESUMABLE_CHANGES and old.get(k, default[k]) != new[k]]
    if diff:
        k = diff[0]
        raise UserError(
            f"{path} was trained with {k}={old.get(k, default[k])!r}, not {new[k]!r}: resume "
            "with the same config, or train into a new --out"
        )
    if doc.get("data") != data:  # other episodes: the batch stream would not be the same
        raise UserError(
            f"{path} was trained on other episodes than --data holds now: resume with the same "
            "data, or start a new --out with --set init=<this run>/final to train on"
        )
    # the same episodes re-recorded (or edited) are other bytes; a moved folder is not
    digests = [s["sha256"] for s in sources]
    if "data_digests" in doc and doc["data_digests"] != digests:
        d = next(i for i, (a, b) in enumerate(zip(doc["data_digests"], digests, strict=True))
                 if a != b)
        raise UserError(
            f"{path} was trained on other files than --data {sources[d]['path']} holds now "
            "(its content digest differs): resume with the same data, or start a new --out "
            "with --set init=<this run>/final to train on"
        )


def _check_out(out: Path, have: list[Path], resume: bool) -> None:
    """Refuse to train over an earlier run's results unless continuing it."""
    if not have and (out / "final").exists():
        # Its step checkpoints are gone: a resume would start over and replace final/.
        raise UserError(
            f"{out} holds a finished training run (final/) but no checkpoints/step_* to "
            f"resume from: choose another --out (--set init={out / 'final'} trains on from it)"
        )
    earlier = have[-1].name if have else METRICS if (out / METRICS).exists() else None
    if earlier and not resume:
        raise UserError(
            f"{out} already holds a training run ({earlier}): pass --resume "
            "to continue it, or choose another --out"
        )


@dataclasses.dataclass
class Run:
    """What one training run is made of (rank 0 holds the writers)."""

    cfg: TrainConfig
    place: Place
    data: DemoData
    model: policy.CoreVLA
    stats: dict
    opt: torch.optim.AdamW
    ema: AveragedModel | None
    start: int
    meta: dict
    train_ids: np.ndarray  # sample ids trained on
    val_ids: np.ndarray  # held-out sample ids (may be empty)
    order: BatchOrder | MixedOrder  # step -> positions into train_ids


def prepare(cfg: TrainConfig, data_roots: list[str], out: Path, resume: bool, meta: dict) -> Run:
    place = setup(cfg.device)
    if cfg.threads and place.device.type == "cpu":
        torch.set_num_threads(cfg.threads)
    if cfg.batch % place.world:
        raise UserError(
            f"batch {cfg.batch} does not split over {place.world} processes: "
            f"pick a multiple of {place.world}"
        )
    have = ckpt.step_dirs(out)
    _check_out(out, have, resume)
    pcfg = policy_config(cfg)
    data = DemoData(
        data_roots,
        pcfg.cameras,
        pcfg.image_size,
        pcfg.horizon,
        pcfg.state_dim,
        pcfg.action_dim,
        pcfg.uses_depth,
        cfg.action_stream,
        cfg.creep_speed,
    )
    train_ids, val_ids = data.split(cfg.val_episodes)
    order, mix = batch_order(data.ep_dataset[data.ep_of[train_ids]], cfg.batch, cfg.seed,
                             cfg.mix_power)
    model, stats, lineage = build_model(cfg, pcfg, data.stats())
    if lineage is not None:
        meta = {**meta, "init_from": lineage}
    model.to(place.device).train()
    ema = (
        AveragedModel(model, multi_avg_fn=ema_update(cfg.ema), use_buffers=True)
        if cfg.ema > 0
        else None
    )
    opt = make_optimizer(model, cfg)
    sources = data_sources(data_roots, data)
    start, revisions = 0, []
    if have:
        doc, tensors = ckpt.read_state(have[-1])
        _check_resume(doc, cfg, data.describe(train_ids), sources, have[-1])
        ckpt.restore(doc, tensors, model, ema, opt, place.device)
        start, revisions = int(doc["step"]), list(doc.get("code_revisions", []))
        meta = {**meta, "elapsed_before_s": doc.get("elapsed_s", 0.0)}
    code = code_revision()
    if not revisions or revisions[-1] != code:  # each session's code, in order
        revisions.append(code)
    if len(val_ids):
        meta = {**meta, "validation_data": data.describe(val_ids)}
    if pcfg.image_encoder != "scratch":  # where its starting weights came from
        meta = {**meta, "image_encoder": {"name": pcfg.image_encoder,
                                          "train": pcfg.encoder_train,
                                          "weights": efficientnet.PACKAGE,
                                          "sha256": efficientnet.WEIGHTS_SHA256}}
    meta = {
        **meta,
        "data": data.describe(train_ids),
        "data_mix": mix,
        "data_sources": sources,
        "code_revisions": revisions,
        "train_config": stack_config.to_dict(cfg),
        "policy_config": pcfg.name,
        "device": place.describe(),
        "world_size": place.world,
        "dataset_frames": len(data),
        "torch": torch.__version__,
    }
    return Run(cfg, place, data, model, stats, opt, ema, start, meta, train_ids, val_ids, order)


def data_sources(roots: list[str], data: DemoData) -> list[dict]:
    """Per --data: its absolute path and the digest of the files read from it
    (stack/data/digest.py), aligned with meta["data"]."""
    out = []
    for d, root in enumerate(roots):
        lerobot = root.startswith(LEROBOT)
        folder = Path(root.removeprefix(LEROBOT))
        episodes = [e.path for e, k in zip(data.episodes, data.ep_dataset, strict=True) if k == d]
        out.append({"path": f"{LEROBOT if lerobot else ''}{folder.resolve()}",
                    **dataset_digest(folder, lerobot, None if lerobot else episodes)})
    return out


def _window_row(
    step: int,
    sums: dict,
    n: int,
    lrs: dict,
    util: torch.Tensor,
    place: Place,
    layers: list[int],
    rate: float,
    elapsed: float,
) -> dict:
    vals = place.mean(torch.stack([sums[k] for k in WINDOW_KEYS]) / n)
    util = place.mean(util / n) if util.numel() else util
    row: dict[str, Any] = {"step": step,
                           **{k: float(v) for k, v in zip(WINDOW_KEYS, vals, strict=True)}}
    row.update(
        {
            "lr": lrs,
            "core_layers": layers,
            "expert_util": util.tolist(),
            "steps_per_s": rate,
            "elapsed_s": elapsed,
        }
    )
    return row


@torch.no_grad()
def validate(run: Run) -> dict[str, float]:
    """Flow-matching loss on fixed held-out batches, with depth as recorded (z_mod = 1
    wherever the frame has depth: no modality dropout) and without (z_mod = 0).

    The samples, noise and flow times are the same at every evaluation, so the curve
    moves only with the weights (the EMA weights when EMA is on: what ships).
    """
    cfg = run.cfg
    model = run.ema.module if run.ema is not None else run.model
    ids = np.random.default_rng([cfg.seed, 7]).permutation(run.val_ids)
    ids = ids[: cfg.val_batches * cfg.batch]
    out: dict[str, list[float]] = {"val_fm": [], "val_fm_no_depth": []}
    for i, chunk in enumerate(np.array_split(ids, min(cfg.val_batches, len(ids)))):
        batch = _to(run.data.batch(chunk), run.place.device)
        gen = noise_generator(cfg.seed, 2**40 + i, 0, run.place.device)
        out["val_fm"].append(float(model.loss(batch, gen, p_drop=0.0)[1]["fm"]))
        if model.cfg.uses_depth:  # the RGB-only path: depth marked unavailable
            batch["depth_valid"] = torch.zeros_like(batch["depth_valid"])
            gen = noise_generator(cfg.seed, 2**40 + i, 0, run.place.device)
            out["val_fm_no_depth"].append(float(model.loss(batch, gen, p_drop=0.0)[1]["fm"]))
    return {k: float(np.mean(v)) for k, v in out.items() if v}


def train(run: Run, out: Path, progress: bool = True) -> dict:
    """Train from run.start to cfg.steps; -> the last metrics row (rank 0) or {}."""
    cfg, place, model = run.cfg, run.place, run.model
    loss_fn: nn.Module = LossModule(model)
    if place.distributed:
        # Experts a step routes no token to, or the depth projector on an all-z_mod=0
        # batch, get no gradient: DDP must be told to expect that.
        ids = [place.device.index] if place.device.type == "cuda" else None
        loss_fn = DistributedDataParallel(loss_fn, device_ids=ids, find_unused_parameters=True)
    log = MetricsLog(out, run.start, cfg.rerun) if place.main else None
    pbar = bar(
        cfg.steps, f"train {run.meta['policy_config']}", "step", enabled=progress and place.main
    )
    pbar.update(run.start)
    window = _Window(place.device)
    elapsed0 = float(run.meta.get("elapsed_before_s", 0.0))
    t_start = time.perf_counter()
    row: dict = {}
    params = [p for p in model.parameters() if p.requires_grad]
    try:  # an error or Ctrl-C still closes train.rrd (its footer) and the progress bar
        for step in range(run.start, cfg.steps):
            lrs, loss, info, norm = _optimize(run, loss_fn, params, _batch(run, step),
                                              step)
            window.add(loss, info, norm)
            done = step + 1
            val_now = len(run.val_ids) > 0 and (done % cfg.val_every == 0 or done == cfg.steps)
            if done % cfg.log_every == 0 or done == cfg.steps or val_now:
                row = window.row(done, lrs, place, list(model.cfg.routed_layers),
                                 elapsed0 + time.perf_counter() - t_start)
                _log_row(run, row, val_now, log, pbar)
                window.reset()
            pbar.update(1)
            if done % cfg.checkpoint_every == 0 or done == cfg.steps:
                _checkpoint(run, out, done, elapsed0 + time.perf_counter() - t_start)
                if log is not None:
                    log.plot(f"stack train {run.meta['policy_config']}")
    finally:
        pbar.close()
        if log is not None:
            log.close()
    if run.start < cfg.steps or not (out / "final").exists():
        _final(run, out)
    return row


def _log_row(run: Run, row: dict, val_now: bool, log: MetricsLog | None, pbar: Any) -> None:
    """Add the held-out losses when due (rank 0), write the row, show it on the bar."""
    if val_now and run.place.main:
        row.update(validate(run))
    if log is not None:
        log.log(row)
    held = f" val {row['val_fm']:.4f}" if "val_fm" in row else ""
    pbar.set_postfix_str(
        f"loss {row['loss']:.4f} fm {row['fm']:.4f} "
        f"sel {row['sel']:.4f} moe {row['moe']:.3f}{held}"
    )


def _batch(run: Run, step: int) -> dict:
    """This rank's share of the step's batch, augmented (seeded by step and rank), on
    the device."""
    cfg, place = run.cfg, run.place
    per = cfg.batch // place.world
    ids = run.train_ids[run.order.at(step)[place.rank * per : (place.rank + 1) * per]]

    def rng(stream: int) -> np.random.Generator:
        return np.random.default_rng([cfg.seed, step, place.rank, stream])

    batch = random_shift(run.data.batch(ids), cfg.augment_shift, rng(1))
    batch = random_crop(batch, cfg.crop_scale, rng(4))
    batch = state_noise(batch, cfg.state_noise, rng(2))
    batch = sensor_holes(batch, cfg.sensor_holes, rng(3), cfg.sensor_px)
    # last: the depth camera's holes above are found from the scene's own colours
    batch = color_jitter(batch, cfg.jitter_brightness, cfg.jitter_contrast,
                         cfg.jitter_saturation, cfg.jitter_hue, rng(5))
    return _to(batch, place.device)


def _optimize(run: Run, loss_fn: nn.Module, params: list[torch.Tensor], batch: dict,
              step: int) -> tuple[dict, torch.Tensor, dict, torch.Tensor]:
    """One optimizer step (and the EMA's): the learning rates, loss, its parts, grad norm.
    A non-finite loss or gradient stops training with one line."""
    cfg, opt = run.cfg, run.opt
    lrs = set_lr(opt, step, cfg)
    loss, info = loss_fn(batch, noise_generator(cfg.seed, step, run.place.rank, run.place.device))
    opt.zero_grad(set_to_none=True)
    loss.backward()
    norm = nn.utils.clip_grad_norm_(params, cfg.clip if cfg.clip > 0 else math.inf)
    if not (torch.isfinite(loss) and torch.isfinite(norm)):
        raise UserError(
            f"the loss became {float(loss)} at step {step}: lower the learning rates or "
            "check the data, then --resume from the last checkpoint"
        )
    opt.step()
    if run.ema is not None:
        run.ema.update_parameters(run.model)
    return lrs, loss, info, norm


WINDOW_KEYS = ("loss", "fm", "sel", "moe", "grad_norm", "z_mod_rate")


class _Window:
    """One logging window's sums, kept on the device (no host sync at every step)."""

    def __init__(self, device: torch.device) -> None:
        self.device = device
        self.reset()

    def reset(self) -> None:
        self.sums = {k: torch.zeros((), device=self.device) for k in WINDOW_KEYS}
        self.util, self.n, self.t0 = torch.zeros(0), 0, time.perf_counter()

    def add(self, loss: torch.Tensor, info: dict, norm: torch.Tensor) -> None:
        figures = {"loss": loss, "grad_norm": norm,
                   **{k: info[k] for k in ("fm", "sel", "moe", "z_mod_rate")}}
        for k in WINDOW_KEYS:
            self.sums[k] = self.sums[k] + figures[k].detach().float()
        u = info["expert_util"].detach().float()
        self.util = self.util.to(u.device) + u if self.util.numel() else u.clone()
        self.n += 1

    def row(self, step: int, lrs: dict, place: Place, layers: list[int],
            elapsed: float) -> dict:
        rate = self.n / (time.perf_counter() - self.t0)
        return _window_row(step, self.sums, self.n, lrs, self.util, place, layers, rate,
                           elapsed)


def _checkpoint(run: Run, out: Path, step: int, elapsed: float) -> None:
    if run.place.main:
        meta = {**run.meta, "step": step, "elapsed_s": elapsed, "ema": run.cfg.ema > 0}
        state = {
            "train_config": meta["train_config"],
            "data": meta["data"],
            "data_digests": [s["sha256"] for s in meta["data_sources"]],
            "code_revisions": meta["code_revisions"],
            "elapsed_s": elapsed,
            "seed": run.cfg.seed,
            "rng": "stateless: batch_order(seed, mix_power) and noise_generator(seed, step, "
                   "rank)",
        }
        ckpt.save(
            out, step, run.model, run.ema, run.opt, run.stats, meta, state, run.cfg.keep_checkpoints
        )
    run.place.barrier()


def _final(run: Run, out: Path) -> None:
    """OUT/final: the last step checkpoint's policy files alone (small, shippable)."""
    if run.place.main:
        last = ckpt.step_dirs(out)[-1]
        tmp = out / "final.partial"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        for name in ("config.json", "model.safetensors"):
            shutil.copy2(last / name, tmp / name)
        shutil.rmtree(out / "final", ignore_errors=True)
        tmp.rename(out / "final")
    run.place.barrier()
