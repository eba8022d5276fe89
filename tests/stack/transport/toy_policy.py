"""A small policy with the face of a real one, for transport tests.

A real computation (a seeded linear map of the state and of each camera's mean colour
and depth, plus seeded noise), so that a wrong byte anywhere in a request changes the
chunk; not a constant.
"""

from __future__ import annotations

import numpy as np

CAMERAS = ["cam_high", "cam_left_wrist", "cam_right_wrist"]


class ToyPolicy:
    cameras = CAMERAS
    image_size = 32
    action_dim = 14
    horizon = 9  # rows of a chunk (H + 1), as on the policy face
    state_dim = 14
    supports_guidance = True
    uses_depth = True
    num_action_tokens = 9
    capacity_ratio = 0.5

    def __init__(self, weights_seed: int = 7):
        rng = np.random.default_rng(weights_seed)
        self.w_state = rng.normal(size=(14, self.horizon * 14)).astype(np.float32)
        self.w_cam = rng.normal(size=(len(CAMERAS) * 4, self.horizon * 14)).astype(
            np.float32
        )
        self.name = f"toy{weights_seed}"
        self.fingerprint = f"toy-weights-{weights_seed}"

    def infer(self, obs, z_mod=1, seed=0, guide=None):
        feats = np.zeros(len(CAMERAS) * 4, np.float32)
        for i, cam in enumerate(CAMERAS):
            img = obs["images"].get(cam)
            if img is not None:
                feats[4 * i : 4 * i + 3] = img.reshape(-1, 3).mean(0) / 255.0
            d = obs.get("depth", {}).get(cam)
            if d is not None and z_mod:
                feats[4 * i + 3] = float(np.nanmean(d))
        noise = np.random.default_rng(seed).normal(size=(self.horizon, 14)) * 1e-3
        flat = obs["state"].astype(np.float32) @ self.w_state + feats @ self.w_cam
        actions = (flat.reshape(self.horizon, 14) * 1e-2 + noise).astype(np.float32)
        if guide is not None:
            w = np.clip(guide["weights"], 0, guide["max_weight"])[:, None]
            actions = (actions + w * (guide["actions"] - actions)).astype(np.float32)
        routing = [
            {"layer": layer, "selected": np.arange(4, dtype=np.int64) + layer,
             "experts": (np.arange(4, dtype=np.int64) * (seed + 1)) % 6,
             "n_general": 4, "n_modality": 2}
            for layer in range(2)
        ]
        return {"actions": actions, "routing": routing}


def observation(seed: int = 0, size: int = 32, with_depth: bool = True) -> dict:
    rng = np.random.default_rng(seed)
    obs = {
        "images": {c: rng.integers(0, 256, (size, size, 3), dtype=np.uint8) for c in CAMERAS},
        "depth": (
            {c: rng.uniform(0.2, 2.0, (size, size)).astype(np.float32) for c in CAMERAS}
            if with_depth else {}
        ),
        "state": rng.normal(size=14).astype(np.float32),
        "prompt": "fold the cloth",
    }
    return obs
