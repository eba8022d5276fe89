"""Checkpoints: `model.safetensors` + `config.json` (config, stats, meta). Never pickle.

Loading checks the format, the config and every tensor's name and shape, and fails with
one line naming what does not match.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from policy.configs import from_dict
from policy.errors import PolicyError
from policy.model import CoreVLA

FORMAT = "core-vla/1"
WEIGHTS, CONFIG = "model.safetensors", "config.json"


def save_checkpoint(model: CoreVLA, out: str | Path, stats: dict | None = None,
                    meta: dict | None = None) -> Path:
    """Write a checkpoint directory; stats (robot units) are set on the model first."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if stats is not None:
        model.set_stats(stats)
    tensors = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    tmp_w, tmp_c = out / (WEIGHTS + ".tmp"), out / (CONFIG + ".tmp")
    save_file(tensors, str(tmp_w))
    info = {"format": FORMAT, "config": model.cfg.to_dict(), "stats": model.stats(),
            "meta": meta or {}}
    tmp_c.write_text(json.dumps(info, indent=1), encoding="utf-8")
    tmp_w.replace(out / WEIGHTS)  # nothing half-written: rename once both are complete
    tmp_c.replace(out / CONFIG)
    return out


def is_checkpoint(path: str | Path) -> bool:
    p = Path(path)
    return (p / CONFIG).is_file() or (p.name == CONFIG and p.is_file())


def load_checkpoint(path: str | Path) -> tuple[CoreVLA, dict]:
    """-> (model, meta). A directory or its config.json."""
    p = Path(path)
    d = p.parent if p.name in (CONFIG, WEIGHTS) else p
    if not (d / CONFIG).is_file():
        raise PolicyError(f"no checkpoint at {d}: expected {CONFIG} and {WEIGHTS} there")
    try:
        info = json.loads((d / CONFIG).read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise PolicyError(f"checkpoint {d}/{CONFIG} is not UTF-8 text: re-save it") from None
    except json.JSONDecodeError:
        raise PolicyError(f"checkpoint {d}/{CONFIG} is not valid JSON: re-save it") from None
    except OSError as e:
        raise PolicyError(f"cannot read checkpoint {d}/{CONFIG}: {e.strerror}") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise PolicyError(
            f"checkpoint {d} has format {info.get('format') if isinstance(info, dict) else None!r},"
            f" this code reads {FORMAT!r}: convert or re-train it"
        )
    # Valid JSON can still hold the wrong shapes (a hand edit, another tool's file).
    for key in ("config", "stats", "meta"):
        if not isinstance(info.get(key, {}), dict):
            raise PolicyError(
                f"checkpoint {d}/{CONFIG}: '{key}' must be a JSON object {{...}}, got "
                f"{json.dumps(info[key])[:40]}: restore the file or re-save the checkpoint"
            )
    cfg = from_dict(info.get("config", {}), where=f"checkpoint {d}")
    if not (d / WEIGHTS).is_file():
        raise PolicyError(f"checkpoint {d} has no {WEIGHTS}: copy the whole directory")
    try:
        tensors = load_file(str(d / WEIGHTS))
    except (SafetensorError, OSError) as e:
        raise PolicyError(f"checkpoint {d}/{WEIGHTS} cannot be read ({e}): re-save it") from None
    model = CoreVLA(cfg)
    want = model.state_dict()
    missing = sorted(set(want) - set(tensors))
    extra = sorted(set(tensors) - set(want))
    shape = sorted(k for k in set(want) & set(tensors) if want[k].shape != tensors[k].shape)
    if missing or extra or shape:
        what = (f"missing {missing[:3]}" if missing else f"unexpected {extra[:3]}" if extra
                else f"shape of {shape[:3]}")
        raise PolicyError(
            f"checkpoint {d} does not match its config ({what}): it was saved by another "
            "version or edited; re-save it"
        )
    model.load_state_dict(tensors)
    if not all(torch.isfinite(t).all() for t in tensors.values() if t.is_floating_point()):
        raise PolicyError(f"checkpoint {d} holds NaN/Inf weights: use an earlier checkpoint")
    return model, info.get("meta", {})
