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
- `overlap`: one control period (20 ms) of the fold's physics with the cloth awake, and
  one capture's drawing (`render_ms`' views), one after the other and at once on two
  threads (MuJoCo's `mj_step` and `mjr_render` release the GIL): `serial_ms`,
  `parallel_ms` and `speedup`, what running them beside each other can buy on this machine
  (`--realtime`'s camera thread, twin/sensors.py).

A task that cannot be built is left out and named in `notes`.
"""

from __future__ import annotations

import os
import threading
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


class _DrawingThread:
    """Draws a state on its own thread (a GL context lives on the thread that made it)."""

    def __init__(self, model, state) -> None:
        self._go, self._done = threading.Event(), threading.Event()
        self.state, self._model, self._stop = state, model, False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        self.draw_async()
        self.wait()  # the first frame uploads meshes and textures: not timed

    def _run(self) -> None:
        renderer = twin.CameraRenderer(self._model, twin.RenderConfig())
        try:
            while True:
                self._go.wait()
                self._go.clear()
                if self._stop:
                    return
                renderer.render(self.state)
                self._done.set()
        finally:
            renderer.close()

    def draw_async(self) -> None:
        self._done.clear()
        self._go.set()

    def wait(self) -> None:
        self._done.wait()

    def close(self) -> None:
        self._stop = True
        self._go.set()
        self._thread.join()


def _overlap_figures(periods: int = 10) -> dict:
    import mujoco

    world = twin.make_world("fold", render=None, physics_dt=0.005, seed=10000)
    world.advance(0.5)  # the cloth settled on the table, awake (no sleeping)
    state = mujoco.MjData(world.model)  # the capture drawn: a copy, as a camera's
    mujoco.mj_copyData(state, world.model, world.data)
    drawer = _DrawingThread(world.model, state)
    physics, drawing, serial, parallel = [], [], [], []
    try:
        for _ in range(periods):
            t0 = time.perf_counter()
            world.advance(0.02)
            t1 = time.perf_counter()
            drawer.draw_async()
            drawer.wait()
            t2 = time.perf_counter()
            drawer.draw_async()
            world.advance(0.02)
            drawer.wait()
            t3 = time.perf_counter()
            physics.append(t1 - t0)
            drawing.append(t2 - t1)
            serial.append(t2 - t0)
            parallel.append(t3 - t2)
    finally:
        drawer.close()
        world.close()
    med = {k: 1000.0 * float(np.median(v)) for k, v in
           (("physics_ms", physics), ("render_ms", drawing), ("serial_ms", serial),
            ("parallel_ms", parallel))}
    return {**{k: round(v, 2) for k, v in med.items()},
            "speedup": round(med["serial_ms"] / med["parallel_ms"], 2)}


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
        "overlap": _overlap_figures(),
        "image_size": 224,
        "cpu_threads": os.cpu_count(),
    }
    if notes:
        figures["notes"] = notes
    return figures
