"""Training checkpoints that resume exactly, as safetensors + JSON (never pickle).

    OUT/checkpoints/step_000500/
        config.json, model.safetensors   a policy checkpoint (`policy.load` reads it; the
                                         EMA weights when EMA is on)
        trainer.safetensors              raw weights, EMA weights, AdamW moments
        trainer.json                     step, optimizer groups, config: written last
    OUT/final/                           the policy of the last step, nothing else

A checkpoint directory is written as `<name>.partial` and renamed when whole, so a
crash mid-write leaves the previous checkpoint as the latest.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

import policy
from stack.errors import UserError

FORMAT = "core-vla-stack/train-state"
VERSION = 1
STATE_WEIGHTS, STATE_JSON = "trainer.safetensors", "trainer.json"


def checkpoints_dir(out: Path) -> Path:
    return Path(out) / "checkpoints"


def step_dirs(out: Path) -> list[Path]:
    """Complete step checkpoints, oldest first."""
    d = checkpoints_dir(out)
    if not d.is_dir():
        return []
    return sorted(
        p
        for p in d.glob("step_*")
        if p.is_dir() and not p.name.endswith(".partial") and (p / STATE_JSON).is_file()
    )


def _opt_tensors(opt: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], list[dict]]:
    sd = opt.state_dict()
    tensors = {
        f"opt.{i}.{k}": v.detach().cpu().contiguous()
        for i, st in sd["state"].items()
        for k, v in st.items()
    }
    return tensors, sd["param_groups"]


def save(
    out: Path,
    step: int,
    model: torch.nn.Module,
    ema: torch.nn.Module | None,
    opt: torch.optim.Optimizer,
    stats: dict,
    meta: dict,
    state: dict[str, Any],
    keep: int,
) -> Path:
    """Write `checkpoints/step_<step>` (step = the next step to train) and prune old ones."""
    final = checkpoints_dir(out) / f"step_{step:07d}"
    tmp = final.with_name(final.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    policy.save_checkpoint(ema.module if ema is not None else model, tmp, stats, meta)
    tensors, groups = _opt_tensors(opt)
    tensors.update(
        {f"model.{k}": v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    )
    if ema is not None:
        tensors.update(
            {f"ema.{k}": v.detach().cpu().contiguous() for k, v in ema.state_dict().items()}
        )
    save_file(tensors, str(tmp / STATE_WEIGHTS))
    doc = {"format": FORMAT, "version": VERSION, "step": step, "param_groups": groups, **state}
    (tmp / STATE_JSON).write_text(json.dumps(doc, indent=1))
    shutil.rmtree(final, ignore_errors=True)
    tmp.rename(final)
    for old in step_dirs(out)[:-keep]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def read_state(path: Path) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    try:
        doc = json.loads((path / STATE_JSON).read_text())
        tensors = load_file(str(path / STATE_WEIGHTS))
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, SafetensorError) as e:
        raise UserError(
            f"checkpoint {path} cannot be resumed ({type(e).__name__}): delete it to resume "
            "from the one before"
        ) from None
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise UserError(
            f"checkpoint {path} is {doc.get('format')} v{doc.get('version')}, this code resumes "
            f"{FORMAT} v{VERSION}: train into a new --out"
        )
    return doc, tensors


def restore(
    doc: dict[str, Any],
    tensors: dict[str, torch.Tensor],
    model: torch.nn.Module,
    ema: torch.nn.Module | None,
    opt: torch.optim.Optimizer,
    device: torch.device,
) -> None:
    def part(prefix: str) -> dict[str, torch.Tensor]:
        n = len(prefix)
        return {k[n:]: v for k, v in tensors.items() if k.startswith(prefix)}

    model.load_state_dict(part("model."))
    if ema is not None:
        saved = part("ema.")
        if not saved:
            raise UserError("the checkpoint was trained without EMA: resume with ema: 0")
        ema.load_state_dict(saved)
    state: dict[int, dict[str, torch.Tensor]] = {}
    for k, v in part("opt.").items():
        i, name = k.split(".", 1)
        state.setdefault(int(i), {})[name] = v if name == "step" else v.to(device)
    groups = [{**g, "betas": tuple(g["betas"])} for g in doc["param_groups"]]
    opt.load_state_dict({"state": state, "param_groups": groups})
