"""`stack bench twin`: how fast the digital twin runs.

- `physics_realtime_factor` per task: simulated seconds per wall second of MuJoCo's
  physics alone over a whole episode of the task's scripted expert through `stack run`'s
  path (for fold: the grasp, the fold and the folded cloth resting to the end), timed by
  `stack bench episode`'s stage clock on seed 10000; the scorer is not in it.
- `physics_step_ms` per task: wall time of one physics step over that episode;
  `episode_sim_s` how long the episode ran.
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
from stack.bench.episode import measure  # noqa: E402
from twin.depth_noise import DepthNoise  # noqa: E402

RENDER_REPEATS = 15


def _realtime_factor(task: str) -> tuple[float, float, float]:
    m = measure(task, True, policy="scripted", record=False)
    physics_s, sim_s = m["stages"]["physics"], m["sim_s"]
    steps = sim_s / m["physics_dt"]
    return sim_s / physics_s, 1000.0 * physics_s / steps, sim_s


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
    rtf, step_ms, sim_s, notes = {}, {}, {}, []
    for task in twin.task_names():
        try:
            rtf[task], step_ms[task], sim_s[task] = _realtime_factor(task)
        except Exception as exc:  # a task under construction must not sink the others' figures
            notes.append(f"{task}: not measured ({type(exc).__name__}: {exc})")
    figures = {
        "physics_realtime_factor": {k: round(v, 2) for k, v in rtf.items()},
        "physics_step_ms": {k: round(v, 3) for k, v in step_ms.items()},
        "episode_sim_s": sim_s,
        **_render_figures(),
        "image_size": 224,
        "cpu_threads": os.cpu_count(),
    }
    if notes:
        figures["notes"] = notes
    return figures
