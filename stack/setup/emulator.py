"""An emulated ALOHA (robots/aloha/emulator) from the stack's configs: its physics the twin
of a task (as `stack run --robot aloha_twin` builds it) or the servos' own response, its
leaders replaying the twin's scripted expert as a teleoperator's hands would."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robots.aloha.emulator.aloha import EmulatedAloha
from robots.aloha.emulator.physics import REAL, ServoPhysics, TwinPhysics
from stack.errors import UserError
from stack.setup.robots import make_backend
from stack.setup.run_config import load_run_config


def make_emulator(task: str, folder: Path, *, physics: str = "twin", seed: int = 0,
                  faults: list[str] = (), camera_hz: float = 10.0, camera_size: int = 96
                  ) -> tuple[EmulatedAloha, object | None]:
    """(the emulated robot, not started; the twin behind it or None). With the twin and
    camera_hz > 0, its cameras (RGB; no depth camera on the emulated robot) are served."""
    cfg = load_run_config("aloha_twin", task)
    twin, leaders, frames = None, None, None
    if physics == "twin":
        cfg.robot.twin.camera.depth = False
        cfg.robot.twin.camera.rate_hz = max(camera_hz, 1.0)
        # rendering shares the emulator's loop with the physics: small frames keep it on
        # time (the shipped policies see 96 x 96 anyway)
        cfg.robot.twin.camera.width = cfg.robot.twin.camera.height = camera_size
        twin = make_backend(cfg.robot, cfg.task, seed=seed)
        twin.connect()
        world_physics = TwinPhysics(twin, dt=1.0 / cfg.robot.control_hz)
        leaders = _expert_leaders(twin)
        frames = _frames(twin) if camera_hz > 0 else None
    else:
        world_physics = ServoPhysics()
    try:
        emu = EmulatedAloha(folder, world_physics, leaders=leaders, seed=seed, faults=faults,
                            cameras=frames, camera_hz=max(camera_hz, 1e-3),
                            camera_names=tuple(cfg.robot.cameras))
    except ValueError as e:
        raise UserError(f"stack emulate: {e}") from None
    return emu, twin


def _frames(twin):
    def frames() -> dict[str, np.ndarray]:
        return {c: f.rgb for c, f in twin.read().cams.items() if f.rgb is not None}

    return frames


def _expert_leaders(twin):
    """The leaders at each instant: the twin expert's next target, in real units."""
    expert = twin.scripted_policy()
    d = twin.description

    def leaders(_t: float) -> np.ndarray:
        a = expert.infer({}, z_mod=1)["actions"][0].astype(np.float64)
        return d.to_native(a, REAL)

    return leaders
