"""`stack bench episode`: where one episode's wall time goes, stage by stage.

One whole episode per row, through the same path as `stack run` (setup.assemble), with
the shipped policy of its task, on a held-out seed: fold with depth, fold without depth,
pick_vegetables with depth. Each stage's wall time is measured by timing the parts'
own methods for this run only (the episode is the same: its command digest is the one
`stack run` gives):

- `physics`: the twin's `World.advance` (MuJoCo's steps), less the scorer inside it;
- `scorer`: the task's rubric (`update` after each advance, `score()` each step);
- `rendering`: the cameras' frames (`CameraRenderer.render_camera`: only the frames a
  reader asked for are drawn, twin/sensors.py); `depth_noise`: the depth model;
- `monitors`: the safety layer's step (health, z_mod, supervisor: `LoopSafety.observe`);
- `policy`: `infer` on the loop's thread; a local model computes beside the loop (on
  simulated time too, stack/runtime/channel.py), where its seconds are `policy_beside`
  and what the loop waited for its chunks falls in `rest`;
- `executor`: blending, limits, ruckig and the guard (`Executor.step`);
- `recording`: the recorder's share of the loop's thread (its writer has its own);
- `rest`: everything else of the loop (reading, the channel, subscribers, summary).

`prepare_s` is the set-up before the first step (configs, checkpoint), in-process.
"""

from __future__ import annotations

import functools
import os
import threading
import time
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

STAGES = ("physics", "scorer", "rendering", "depth_noise", "monitors", "policy", "executor",
          "recording", "rest")
SEED = 10000  # the first held-out seed (`stack run`'s default)
CASES = (  # label, task, depth
    ("fold_depth", "fold", True),
    ("fold_nodepth", "fold", False),
    ("pick_vegetables_depth", "pick_vegetables", True),
)


class StageClock:
    """Wall time per stage, from the parts' own methods wrapped for one run. Stages nest
    (the scorer inside physics; a frame drawn for the monitors, the policy's input or the
    recorder inside theirs): a nested stage's time counts for it alone."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(STAGES, 0.0)
        self.beside: dict[str, float] = {}  # stages timed off the loop's thread: not its wall
        self._loop = threading.get_ident()  # made on the loop's thread
        self._open: list[str] = []  # the stages running now, outermost first
        self.physics_dt: float | None = None  # the twin's, once instrumented

    def timed(self, stage: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        if threading.get_ident() != self._loop:
            try:
                return fn(*args, **kwargs)
            finally:
                self.beside[stage] = self.beside.get(stage, 0.0) + time.perf_counter() - t0
        self._open.append(stage)
        try:
            return fn(*args, **kwargs)
        finally:
            self._open.pop()
            dt = time.perf_counter() - t0
            self.seconds[stage] += dt
            if self._open:
                self.seconds[self._open[-1]] -= dt

    def wrap(self, obj: Any, method: str, stage: str) -> None:
        fn = getattr(obj, method)

        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            return self.timed(stage, fn, *args, **kwargs)

        setattr(obj, method, timed)

    def instrument(self, parts: Any) -> None:
        """Wrap what one episode's loop calls (stack.runtime.episode.EpisodeParts)."""
        twin = parts.robot.twin
        if twin is not None:
            world = twin.world
            self.physics_dt = world.physics_dt
            self.wrap(world, "advance", "physics")
            self.wrap(world.task, "update", "scorer")
            self.wrap(world, "score", "scorer")
            self.wrap(world.renderer(), "render_camera", "rendering")
            noise = twin.sensors.noise  # frozen models: time them through a stand-in
            for cam, model in noise.items():
                noise[cam] = _TimedNoise(model, self)
        self.wrap(parts.safety, "observe", "monitors")
        self.wrap(parts.policy, "infer", "policy")
        self.wrap(parts.executor, "step", "executor")
        from stack.recorder import Recorder

        for sub in parts.subscribers:
            if isinstance(sub, Recorder):
                self.wrap(sub, "on_step", "recording")

    def split(self, wall_s: float) -> dict[str, float]:
        """Seconds per stage, `rest` the remainder."""
        out = dict(self.seconds)
        out["rest"] = max(0.0, wall_s - sum(v for k, v in out.items() if k != "rest"))
        return out


class _TimedNoise:
    """A depth-noise model whose apply() is timed (the model itself is frozen)."""

    def __init__(self, model: Any, clock: StageClock) -> None:
        self.model, self.clock = model, clock

    def apply(self, *args: Any, **kwargs: Any) -> Any:
        return self.clock.timed("depth_noise", self.model.apply, *args, **kwargs)

    def apply_to_frame(self, *args: Any, **kwargs: Any) -> Any:  # the sensors' call
        return self.clock.timed("depth_noise", self.model.apply_to_frame, *args, **kwargs)


def measure(task: str, depth: bool, *, policy: str | None = None, seed: int = SEED,
            overrides: list[str] = (), record: bool = True,
            out_dir: Any = None) -> dict[str, Any]:
    """One instrumented episode: its summary and its seconds per stage."""
    import tempfile
    from pathlib import Path

    from stack.setup import assemble

    t0 = time.perf_counter()
    ctx = assemble.prepare(robot="aloha_twin", task=task, policy=policy, faults=[],
                           overrides=list(overrides), depth=depth, realtime=False)
    prepare_s = time.perf_counter() - t0
    clock = StageClock()
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(out_dir or tmp)
        summary = assemble.run_one(ctx, seed, where if record else None, record=record,
                                   progress_desc=None, instrument=clock.instrument)
    wall = float(summary["wall_time_s"])
    return {"summary": summary, "prepare_s": prepare_s, "wall_s": wall,
            "sim_s": float(summary["sim_time_s"]), "stages": clock.split(wall),
            "beside": dict(clock.beside), "physics_dt": clock.physics_dt}


def run(cases: tuple[tuple[str, str, bool], ...] = CASES) -> dict[str, Any]:
    import sys

    figures: dict[str, Any] = {"seed": SEED}
    for label, task, depth in cases:
        print(f"bench episode: {label} ...", file=sys.stderr, flush=True)
        m = measure(task, depth)
        s = m["summary"]
        figures[f"{label}_policy"] = s["policy"]
        figures[f"{label}_success"] = s["success"]
        figures[f"{label}_sim_s"] = m["sim_s"]
        figures[f"{label}_wall_s"] = round(m["wall_s"], 2)
        figures[f"{label}_sim_per_wall"] = round(m["sim_s"] / m["wall_s"], 3)
        figures[f"{label}_prepare_s"] = round(m["prepare_s"], 2)
        for stage, sec in m["stages"].items():
            figures[f"{label}_{stage}_s"] = round(sec, 3)
            figures[f"{label}_{stage}_share"] = round(sec / m["wall_s"], 3)
        for stage, sec in m["beside"].items():
            figures[f"{label}_{stage}_beside_s"] = round(sec, 3)
    return figures
