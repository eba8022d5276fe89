"""`stack bench twin`: how fast the digital twin runs.

- `physics_realtime_factor` per task: simulated seconds per wall second while the task's
  scripted expert drives the arms (`twin.rollout.run_expert`: targets set every 20 ms
  control step, physics at the task's dt, the scorer updated once per control step),
  objects included. The first step, which plans the episode, is not timed. Median of a
  few windows of the episode.
- `physics_step_ms` per task: wall time of one physics step in those windows.
- `render_ms`: the three cameras at 224 x 224, RGB + depth (what a control step with depth
  needs); `render_rgb_ms` and `render_depth_ms` for one stream alone.
- `depth_noise_ms`: one 224 x 224 view through each depth noise model.

A task that cannot be built is left out and named in `notes`.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

import twin  # noqa: E402
from twin.depth_noise import DepthNoise  # noqa: E402
from twin.rollout import run_expert  # noqa: E402

CONTROL_DT = 0.02
WINDOW_S = 2.0  # simulated seconds per timed window
WINDOWS = 3
RENDER_REPEATS = 15


def _realtime_factor(task: str) -> tuple[float, float]:
    world = twin.make_world(task, render=None, seed=0)
    stamps: list[float] = []  # wall clock after each control step
    steps = round(WINDOW_S / CONTROL_DT)
    # The first step plans the episode, so the windows start after it.
    run_expert(world, duration=(WINDOWS * steps + 1) * CONTROL_DT, control_dt=CONTROL_DT,
               on_step=lambda _: stamps.append(time.perf_counter()))
    factors = [WINDOW_S / (stamps[(i + 1) * steps] - stamps[i * steps]) for i in range(WINDOWS)]
    rtf = float(np.median(factors))
    return rtf, 1000.0 * world.physics_dt / rtf


def _median_ms(fn, repeats: int = RENDER_REPEATS) -> float:
    fn()  # warm up (first frame uploads meshes and textures)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(times))


def _render_figures() -> dict:
    world = twin.make_world("pick_vegetables", render=None, seed=0)
    out = {}
    for key, cfg in (
        ("render_ms", twin.RenderConfig()),
        ("render_rgb_ms", twin.RenderConfig(depth=False)),
        ("render_depth_ms", twin.RenderConfig(rgb=False)),
    ):
        renderer = twin.CameraRenderer(world.model, cfg)
        out[key] = _median_ms(lambda r=renderer: r.render(world.data))
        renderer.close()
    renderer = twin.CameraRenderer(world.model, twin.RenderConfig())
    rgb, depth = renderer.render(world.data)["cam_high"]
    renderer.close()
    out["depth_noise_ms"] = {}
    for model in ("camera", "pseudo"):
        noise = DepthNoise(model)
        out["depth_noise_ms"][model] = _median_ms(
            lambda n=noise: n.apply(depth, np.random.default_rng(0), rgb)
        )
    return out


def run() -> dict:
    rtf, step_ms, notes = {}, {}, []
    for task in twin.task_names():
        try:
            rtf[task], step_ms[task] = _realtime_factor(task)
        except Exception as exc:  # a task under construction must not sink the others' figures
            notes.append(f"{task}: not measured ({type(exc).__name__}: {exc})")
    figures = {
        "physics_realtime_factor": {k: round(v, 2) for k, v in rtf.items()},
        "physics_step_ms": {k: round(v, 3) for k, v in step_ms.items()},
        **_render_figures(),
        "image_size": 224,
        "cpu_threads": os.cpu_count(),
    }
    if notes:
        figures["notes"] = notes
    return figures
