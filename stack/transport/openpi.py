"""openpi's ALOHA observation and reply, and our policy face's, one into the other.

openpi's ALOHA runtime (its examples/aloha_real/env.py) sends `{"state": [14], "images":
{cam: uint8 [3, H, W]}, "prompt": str}` (`prompt` optional; `cam_low` among the cameras
on its robots) and reads `{"actions": [n, 14]}` back. The policy face takes frames
H x W x 3 at its own size, depth in metres and a `z_mod`, so a served policy gets the
frames transposed and letterboxed here. Two keys of ours ride along where both ends are
the stack: `depth` ({cam: float32 [H, W]}), `z_mod` (what safety decided; left out, 1
when depth covers the policy's cameras) and `seed` (a fixed seed, the same chunk).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from stack.runtime.observation import policy_observation

CAMERAS = ("cam_high", "cam_low", "cam_left_wrist", "cam_right_wrist")  # openpi's ALOHA


class BadObservation(ValueError):
    """An openpi observation the served policy cannot take; the message says why."""


def _frame(cam: str, img: Any) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[0] != 3:
        raise BadObservation(f"images['{cam}'] is {a.dtype}{list(a.shape)}, expected uint8 "
                             "[3, H, W] (openpi's channels-first frames)")
    return np.ascontiguousarray(a.transpose(1, 2, 0))


def _depth(raw: Any) -> dict[str, np.ndarray]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise BadObservation("depth must be a dict {camera: float32 [H, W] metres}")
    out = {}
    for cam, d in raw.items():
        a = np.asarray(d)
        if a.ndim != 2 or not np.issubdtype(a.dtype, np.floating):
            raise BadObservation(f"depth['{cam}'] is {a.dtype}{list(a.shape)}, expected "
                                 "float32 [H, W] metres")
        out[str(cam)] = a.astype(np.float32, copy=False)
    return out


def from_openpi(msg: Any, cameras: Sequence[str], image_size: int | None,
                default_prompt: str | None) -> tuple[dict, int, int]:
    """An openpi observation -> (the policy face's obs, z_mod, seed)."""
    if not isinstance(msg, dict):
        raise BadObservation("the observation must be a map with state, images and prompt")
    images = msg.get("images")
    if not isinstance(images, dict):
        raise BadObservation("images must be a map {camera: uint8 [3, H, W]}")
    missing = [c for c in cameras if c not in images]
    if missing:
        raise BadObservation(f"images lacks {', '.join(missing)}: this policy reads "
                             f"{', '.join(cameras)}")
    prompt = msg.get("prompt", default_prompt)
    if not isinstance(prompt, str):
        raise BadObservation("no prompt: send obs['prompt'] or start the server with --prompt")
    seed = msg.get("seed", 0)
    if type(seed) is not int or not 0 <= seed < 2**31:
        raise BadObservation(f"seed {seed!r} is not a whole number in [0, 2^31)")
    state = np.asarray(msg.get("state", ()))
    if state.dtype.kind not in "fiu" or state.ndim != 1:
        raise BadObservation(f"state is {state.dtype}{list(state.shape)}, expected a vector")
    depth = _depth(msg.get("depth"))
    # openpi's clients send no depth (z_mod 0); ours say what safety decided
    z_mod = msg.get("z_mod", int(all(c in depth for c in cameras)))
    if z_mod not in (0, 1) or (z_mod and not depth):
        raise BadObservation(f"z_mod {z_mod!r} with {'' if depth else 'no '}depth: send 0, or "
                             "1 with depth")
    obs = {"images": {c: _frame(c, images[c]) for c in cameras}, "depth": depth,
           "state": state.astype(np.float32), "prompt": prompt}
    return policy_observation(obs, image_size, tuple(cameras)), int(z_mod), seed


def to_openpi(obs: dict, z_mod: int, seed: int, ours: bool) -> dict[str, Any]:
    """The policy face's obs -> an openpi observation; `ours`: the server is the stack's,
    so depth (when z_mod = 1) and the seed go along."""
    out: dict[str, Any] = {
        "state": np.asarray(obs["state"], np.float32),
        "images": {c: np.ascontiguousarray(np.asarray(f).transpose(2, 0, 1))
                   for c, f in obs["images"].items()},
        "prompt": obs.get("prompt", ""),
    }
    if ours:
        out["seed"], out["z_mod"] = int(seed), int(z_mod)
        if z_mod and obs.get("depth"):
            out["depth"] = {c: np.asarray(d, np.float32) for c, d in obs["depth"].items()}
    return out
