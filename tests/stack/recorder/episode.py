"""Realistic step records for recorder tests: 224x224 frames, 14-vectors, chunks, routing.

The run loop hands the recorder exactly these types; building them here keeps the tests
independent of the twin's speed while using the real robot model for the 3D view.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from robots.aloha.interface import CameraFrame, Observation
from safety.events import Event
from stack.recorder.blueprint import default_joint_names
from stack.runtime.step import ChunkEvent, StepRecord

CAMERAS = ("cam_high", "cam_left_wrist", "cam_right_wrist")
SIZE = 224
HORIZON = 16
SCENE = (
    Path(mujoco.__file__).parents[1] / "gym_aloha" / "assets" / "bimanual_viperx_transfer_cube.xml"
)
HOME = np.array([0, -0.96, 1.16, 0, -0.3, 0, 0.5] * 2)


def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE))


def meta(m: mujoco.MjModel | None = None, seed: int = 0) -> dict:
    return {
        "robot": "aloha_twin",
        "task": "fold",
        "policy": "core_tiny",
        "seed": seed,
        "config": {"robot": {"control_hz": 50}, "task": {"name": "fold"}},
        "control_dt": 0.02,
        "joint_names": default_joint_names(),
        "cameras": list(CAMERAS),
        "model": m if m is not None else model(),
        "num_action_tokens": 24,
    }


def records(n: int, seed: int = 0, replan: int = 8, depth_drop_at: int | None = None):
    """n steps of a slow two-arm motion with a chunk every `replan` steps."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:SIZE, 0:SIZE]
    base_depth = (0.55 + 0.002 * yy).astype(np.float32)
    for step in range(n):
        t = step * 0.02
        q = HOME + 0.2 * np.sin(t + np.arange(14) * 0.3)
        q[[6, 13]] = 0.5 + 0.5 * np.sin(t)
        cams = {}
        for k, cam in enumerate(CAMERAS):
            rgb = np.dstack([(xx + step + 40 * k) % 256, (yy * 2) % 256, (xx + yy) // 2 % 256])
            depth = base_depth.copy()
            depth[60:120, 80 + step % 40 : 140 + step % 40] -= 0.05
            if depth_drop_at is not None and step >= depth_drop_at:
                depth = None
            cams[cam] = CameraFrame(rgb.astype(np.uint8), t, depth, t)
        obs = Observation(t, q.copy(), np.zeros(14), cams)
        chunk = None
        events = []
        if step % replan == 0:
            actions = (q + 0.01 * np.arange(HORIZON + 1)[:, None]).astype(np.float32)
            routing = [
                {
                    "layer": layer,
                    "selected": np.sort(rng.choice(24, 6, replace=False)),
                    "experts": rng.integers(0, 6, 6),
                    "n_general": 4,
                    "n_modality": 2,
                }
                for layer in range(4)
            ]
            chunk = ChunkEvent(actions, step, step + 2, 0.035, routing, trace(rng, step))
        if depth_drop_at is not None and step == depth_drop_at:
            events.append(Event(t, "z_mod_off", "depth cam_high: no frame"))
        depth_ok = depth_drop_at is None or step < depth_drop_at
        health = {
            f"{cam}/rgb": {"state": "ok", "score": 1.0, "reason": ""} for cam in CAMERAS
        } | {
            f"{cam}/depth": {
                "state": "ok" if depth_ok else "failed",
                "score": 1.0 if depth_ok else 0.0,
                "reason": "" if depth_ok else "no frame",
            }
            for cam in CAMERAS
        }
        yield StepRecord(
            step=step,
            t=t,
            obs=obs,
            q_measured=q,
            q_policy=q + 0.01,
            q_limited=q + 0.005,
            q_command=q + 0.002,
            z_mod=int(depth_ok),
            chunk=chunk,
            health=health,
            events=events,
            ground_truth={
                "cloth/vertices": rng.normal(0, 0.05, (81, 3)) + [0, 0.5, 0.05],
                "objects/cloth_corner/pose": np.array([0.1, 0.5, 0.05, 1, 0, 0, 0.0]),
            },
            subgoals={"grasp_lift": step > n // 2, "fold": False},
            policy_input=None,
        )


TRACE_SHAPE = (2, 3, 6)  # Euler steps, draws, selected tokens per layer


def trace(rng: np.random.Generator, step: int) -> dict:
    """A routing trace as policy.Policy(trace_routing=True) reports it: 4 layers."""
    K, S, k = TRACE_SHAPE
    sel = np.sort(np.stack([[rng.choice(24, k, replace=False) for _ in range(S)]
                            for _ in range(K)]), axis=-1)
    layers = [{"layer": layer, "selected": sel.astype(np.int16),
               "experts": rng.integers(0, 6, (K, S, k)).astype(np.int16),
               "gate": rng.uniform(0.2, 1.0, (K, S, k)).astype(np.float32),
               "p": rng.uniform(0, 1, (K, S, 24)).astype(np.float32)} for layer in range(4)]
    return {"z_mod": int(step < 30), "steps": K, "samples": S, "num_action_tokens": 24,
            "n_general": 4, "n_modality": 2, "layers": layers}
