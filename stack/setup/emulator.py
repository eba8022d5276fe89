"""An emulated ALOHA (robots/aloha/emulator) from the stack's configs: its physics the twin
of a task (as `stack run --robot aloha_twin` builds it) or the servos' own response, its
leaders replaying the twin's scripted expert as a teleoperator's hands would, its cameras
drawn from the twin off the physics thread."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robots.aloha.emulator.aloha import EmulatedAloha
from robots.aloha.emulator.physics import REAL, ServoPhysics, TwinPhysics
from robots.aloha.emulator.twin_cameras import TwinCameras
from stack.errors import UserError
from stack.setup.robots import make_backend
from stack.setup.run_config import load_run_config


def make_emulator(task: str, folder: Path, *, physics: str = "twin", seed: int = 0,
                  faults: list[str] = (), camera_hz: float = 30.0,
                  camera_size: int | None = None, depth: bool = True
                  ) -> tuple[EmulatedAloha, object | None]:
    """(the emulated robot, not started; the twin behind it or None). With the twin and
    camera_hz > 0, its cameras are served: RGB, and with `depth` 16-bit depth as a
    RealSense D405 gives it (the twin's depth-camera noise model), `camera_size` pixels
    square (None: the twin config's camera size)."""
    cfg = load_run_config("aloha_twin", task)
    twin, cameras = None, None
    if camera_size is None:
        # Drawn at the twin's size and made the policy's size by the stack, as in a twin
        # run: drawn at the policy's 96 px (and JPEG-coded at that size) the frames differ
        # by 4.7 grey levels on average, and the first chunk by up to 0.08 rad.
        camera_size = cfg.robot.twin.camera.width
    if physics == "twin":
        # the twin backend's own sensors draw nothing here: smallest frames, no depth
        cfg.robot.twin.camera.depth = False
        cfg.robot.twin.camera.width = cfg.robot.twin.camera.height = 8
        twin = make_backend(cfg.robot, cfg.task, seed=seed)
        twin.connect()
        world_physics = TwinPhysics(twin, dt=1.0 / cfg.robot.control_hz)
        if camera_hz > 0:
            cameras = TwinCameras(twin, tuple(cfg.robot.cameras), camera_size, depth,
                                  seed=seed)
    else:
        world_physics = ServoPhysics()
    try:
        emu = EmulatedAloha(folder, world_physics, seed=seed, faults=faults,
                            cameras=cameras, camera_hz=max(camera_hz, 1e-3))
    except ValueError as e:
        raise UserError(f"stack emulate: {e}") from None
    if twin is not None:
        emu.leaders = _expert_leaders(twin, lambda: emu.first_command_at is not None)
    return emu, twin


def _expert_leaders(twin, started):
    """The leaders at each instant: the twin expert's next target, in real units, from the
    stack's first command to the followers (`started()`) on; before it, the pose the expert
    starts from. The expert's plan runs on the world's clock from its first call: made when
    the emulator started, it was over (the arms at rest after the fold) by the time `stack
    teleop`, seconds later, recorded its first episode, and every episode stood still."""
    expert = twin.scripted_policy()
    d = twin.description
    rest = d.to_native(d.home, REAL)

    def leaders(_t: float) -> np.ndarray:
        if not started():
            return rest  # the teleoperator's hands wait for the episode
        a = expert.infer({}, z_mod=1)["actions"][0].astype(np.float64)
        return d.to_native(a, REAL)

    return leaders
