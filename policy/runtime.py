"""`Policy`: the face the stack calls. One observation dict in, one chunk (robot units) out."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from policy.configs import PolicyConfig
from policy.errors import PolicyError
from policy.model import CoreVLA


class Policy:
    supports_guidance = True

    def __init__(self, model: CoreVLA, name: str | None = None, meta: dict | None = None,
                 trace_routing: bool = False):
        self.model = model.eval().requires_grad_(False)
        self.config: PolicyConfig = model.cfg
        self.name = name or model.cfg.name
        self.meta = dict(meta or {})
        # every Euler step's and every draw's routing in out["routing_trace"] (README)
        self.trace_routing = bool(trace_routing)

    # ---- what the loaded config is
    @property
    def horizon(self) -> int:
        return self.config.horizon

    @property
    def action_dim(self) -> int:
        return self.config.action_dim

    @property
    def state_dim(self) -> int:
        return self.config.state_dim

    @property
    def cameras(self) -> tuple[str, ...]:
        return tuple(self.config.cameras)

    @property
    def image_size(self) -> int:
        return self.config.image_size

    @property
    def num_action_tokens(self) -> int:
        return self.config.num_action_tokens

    @property
    def capacity_ratio(self) -> float:
        return self.config.capacity_ratio

    @property
    def uses_depth(self) -> bool:
        return self.config.uses_depth

    # ---- input checks: one line naming the problem and the fix
    def _images(self, obs: dict) -> torch.Tensor:
        imgs = obs.get("images")
        if not isinstance(imgs, dict):
            raise PolicyError("obs['images'] must be a dict {camera: uint8[S,S,3]}")
        S = self.image_size
        out = []
        for cam in self.cameras:
            if cam not in imgs:
                raise PolicyError(
                    f"obs['images'] has no '{cam}': this policy takes {', '.join(self.cameras)}"
                )
            im = np.asarray(imgs[cam])
            if im.dtype != np.uint8 or im.shape != (S, S, 3):
                raise PolicyError(
                    f"obs['images']['{cam}'] is {im.dtype}{list(im.shape)}, expected "
                    f"uint8[{S}, {S}, 3]: resize to the policy's image_size first"
                )
            out.append(im)
        return torch.from_numpy(np.stack(out))[None]

    def _depth(self, obs: dict) -> torch.Tensor:
        d = obs.get("depth")
        if not isinstance(d, dict) or not d:
            raise PolicyError("z_mod = 1 but obs has no 'depth': pass z_mod = 0 without depth")
        S = self.image_size
        out = []
        for cam in self.cameras:
            if cam not in d or d[cam] is None:  # a missing camera: no readings at all
                out.append(np.zeros((S, S), np.float32))
                continue
            dm = np.asarray(d[cam])
            if dm.shape != (S, S) or not np.issubdtype(dm.dtype, np.floating):
                raise PolicyError(
                    f"obs['depth']['{cam}'] is {dm.dtype}{list(dm.shape)}, expected "
                    f"float32[{S}, {S}] metres: resize to the policy's image_size first"
                )
            out.append(dm.astype(np.float32, copy=False))
        return torch.from_numpy(np.stack(out))[None]

    def _state(self, obs: dict) -> torch.Tensor:
        s = np.asarray(obs.get("state", ()), dtype=np.float64)
        if s.shape != (self.state_dim,):
            raise PolicyError(
                f"obs['state'] has shape {list(s.shape)}, expected [{self.state_dim}]"
            )
        if not np.isfinite(s).all():
            raise PolicyError("obs['state'] has NaN or Inf: check the joint readings")
        return torch.from_numpy(s.astype(np.float32))[None]

    def _guide(self, guide: dict) -> dict:
        try:
            a = np.asarray(guide["actions"], dtype=np.float32)
            w = np.asarray(guide["weights"], dtype=np.float32)
            beta = float(guide.get("max_weight", 5.0))
        except (KeyError, TypeError, ValueError):
            raise PolicyError(
                "guide must be {'actions': float32[H+1, A], 'weights': float32[H+1], "
                "'max_weight': float}"
            ) from None
        H, A = self.horizon, self.action_dim
        if a.shape != (H, A) or w.shape != (H,):
            raise PolicyError(
                f"guide actions {list(a.shape)} / weights {list(w.shape)}: expected "
                f"[{H}, {A}] and [{H}]"
            )
        if not (np.isfinite(a).all() and np.isfinite(w).all() and np.isfinite(beta)):
            raise PolicyError("guide has NaN or Inf: pass guide=None to sample without it")
        if w.min() < 0 or w.max() > 1 or beta < 0:
            raise PolicyError("guide weights must lie in [0, 1] and max_weight be >= 0")
        target = self.model.norm_actions(torch.from_numpy(a))[None]
        return {"target": target, "weights": torch.from_numpy(w)[None], "max_weight": beta}

    # ---- inference
    def infer(self, obs: dict, z_mod: int = 1, seed: int = 0, guide: dict | None = None
              ) -> dict[str, Any]:
        if z_mod not in (0, 1):
            raise PolicyError(f"z_mod must be 0 or 1, got {z_mod!r}")
        if not isinstance(obs, dict):
            raise PolicyError("obs must be a dict with images, state, prompt (and depth)")
        prompt = obs.get("prompt", "")
        if not isinstance(prompt, str):
            raise PolicyError("obs['prompt'] must be a str")
        images, state = self._images(obs), self._state(obs)
        z = z_mod if self.uses_depth else 0
        depth = self._depth(obs) if z else None  # z_mod = 0: depth is never even read
        g = self._guide(guide) if guide is not None else None
        m = self.model
        t0 = time.perf_counter()
        with torch.inference_mode(g is None), torch.no_grad():
            prep = m.prepare(images, m.norm_state(state), torch.tensor([z]), depth,
                             prompts=[prompt])
        t1 = time.perf_counter()
        gen = torch.Generator().manual_seed(int(seed))
        noise = torch.randn((self.config.samples, self.horizon, self.action_dim), generator=gen)
        trace = [] if self.trace_routing and self.config.routed_layers else None
        with torch.inference_mode(g is None):
            x, routing = m.sample(prep, noise, g, trace)
        # The mean of the draws (one draw: itself); the routing reported is the first draw's.
        actions = m.denorm_actions(x).mean(0).numpy().astype(np.float32)
        t2 = time.perf_counter()
        out = {"actions": self._robot_units(actions),
               "routing": self._routing(routing),
               "timing": {"encode_ms": (t1 - t0) * 1e3, "denoise_ms": (t2 - t1) * 1e3}}
        if trace is not None:
            out["routing_trace"] = self._trace(trace, z)
            out["timing"]["trace_ms"] = (time.perf_counter() - t2) * 1e3
        return out

    def _robot_units(self, actions: np.ndarray) -> np.ndarray:
        if self.action_dim == 14:  # ALOHA: grippers are normalized to [0, 1]
            actions[:, [6, 13]] = np.clip(actions[:, [6, 13]], 0.0, 1.0)
        if not np.isfinite(actions).all():
            raise PolicyError("the policy produced NaN/Inf actions: check the checkpoint")
        return actions

    def _routing(self, routing: list) -> list[dict]:
        """Per CoRE layer, the final Euler step's selection, tokens in ascending order."""
        cfg, out = self.config, []
        for layer, r in zip(cfg.routed_layers, routing, strict=True):
            sel = r.selected[0].numpy()
            order = np.argsort(sel)
            out.append({"layer": int(layer), "selected": sel[order].astype(np.int64),
                        "experts": r.experts[0].numpy()[order].astype(np.int64),
                        "n_general": cfg.n_general, "n_modality": cfg.n_modality})
        return out

    def _trace(self, steps: list[list], z_mod: int) -> dict[str, Any]:
        """Every Euler step's and every draw's routing, per CoRE layer, as arrays indexed
        [step, draw, ...]; selected tokens ascending, their experts and gates aligned."""
        cfg, layers = self.config, []
        for i, layer in enumerate(cfg.routed_layers):
            sel = torch.stack([step[i].selected for step in steps])  # [K, S, k]
            order = torch.argsort(sel, dim=-1)
            r = [step[i] for step in steps]
            experts = torch.stack([x.experts for x in r])
            gate = torch.stack([x.pi.gather(-1, x.experts[..., None])[..., 0] for x in r])
            layers.append({
                "layer": int(layer),
                "selected": sel.gather(-1, order).numpy().astype(np.int16),
                "experts": experts.gather(-1, order).numpy().astype(np.int16),
                "gate": gate.gather(-1, order).detach().numpy().astype(np.float32),
                "p": torch.stack([x.p for x in r]).detach().numpy().astype(np.float32),
            })
        return {"z_mod": int(z_mod), "steps": len(steps), "samples": int(steps[0][0].p.shape[0]),
                "num_action_tokens": cfg.num_action_tokens, "n_general": cfg.n_general,
                "n_modality": cfg.n_modality, "layers": layers}
