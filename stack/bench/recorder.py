"""`stack bench recorder`: what recording costs, per frame and as a share of the loop.

The loop is the twin's fold scene stepped one control period at a time with its three
cameras (RGB + depth, 224^2, at the robot config's camera rate: 30 Hz against the 50 Hz
loop, so 3 steps in 5 bring new frames) and its ground truth read: the part of a twin
episode step that the recorder has to keep up with, without the policy and executor
(so the share reported is an upper bound for a full episode). Rounds with and without
the recorder alternate so that both see the same machine load.

- `ms_per_frame`: process CPU per recorded control step (each new capture's 3 RGB as
  JPEG and 3 depth as uint16 mm, the four 14-series, health, body poses, cloth points,
  chunks), median over rounds; `ms_per_frame_wall` is the same in wall time (it
  includes waiting for a core). Every capture of every camera is recorded here (the
  recording's worst case; `configs/recording.yaml` keeps the head camera at 5 Hz).
- `overhead_fraction`: (loop time with the recorder - without) / without, the finish
  (drain + footer) included; `on_step_ms_p50`: what `on_step` costs the loop thread.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import resource
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robots.aloha.interface import CameraFrame, Observation
from stack.config import load_yaml, named_config
from stack.recorder import Recorder, RecordingConfig
from stack.recorder.blueprint import default_joint_names
from stack.runtime.step import ChunkEvent, StepRecord
from stack.setup.robots import load_robot_config

EVERY_FRAME = RecordingConfig(image_hz=None, image_cameras=None)

if TYPE_CHECKING:
    from policy.configs import PolicyConfig
    from twin.sensors import CameraSensors

ROUNDS = 3
STEPS_PER_ROUND = 40
FRAMES = 100  # recorded steps for ms_per_frame
CONTROL_DT = 0.02


@functools.lru_cache(maxsize=1)
def shipped_chunks() -> tuple[PolicyConfig, int]:
    """What a fold run records per chunk with the shipped policy: its config (rows, routing
    report's shape) and the executor's replan for it (how often a chunk comes)."""
    from stack.bench.policy import shipped_policy
    from stack.executor.config import load_executor_config

    cfg = shipped_policy().config
    return cfg, load_executor_config().replan_steps(cfg.horizon)


def run(rounds: int = ROUNDS, steps_per_round: int = STEPS_PER_ROUND, seed: int = 0) -> dict:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from twin.sensors import CameraSensors
    from twin.world import make_world

    world = make_world("fold", seed=seed)
    cams = CameraSensors(world, rate_hz=camera_rate_hz())  # the twin's own camera clock
    rng = np.random.default_rng(seed)
    episode_steps = round(load_task_episode_s() / CONTROL_DT)
    with tempfile.TemporaryDirectory(prefix="bench-recorder-") as tmp:
        per_frame = _per_frame(world, cams, rng, Path(tmp) / "frames.rrd")
        loop = _overhead(world, cams, rng, Path(tmp), rounds, steps_per_round)
    world.close()
    steady = (loop["with_s"] - loop["bare_s"]) / loop["bare_s"]
    amortized = loop["start_finish_s"] / (episode_steps * loop["bare_s"] / loop["steps"])
    return {
        "ms_per_frame": per_frame["cpu_ms"],
        "ms_per_frame_wall": per_frame["wall_ms"],
        "ms_per_frame_writer_thread": per_frame["thread_ms"],
        "kb_per_frame": per_frame["kb"],
        "overhead_fraction": round(steady + amortized, 4),
        "overhead_fraction_steady": round(steady, 4),
        "start_finish_ms": round(1e3 * loop["start_finish_s"], 1),
        "episode_steps": episode_steps,
        "loop_ms_per_step": round(1e3 * loop["bare_s"] / loop["steps"], 2),
        "on_step_ms_p50": round(1e3 * float(np.median(loop["on_step"])), 4),
        "dropped_or_light": loop["pressure"],
        "note": "2-core VM shared with other work, figures vary; ms_per_frame is the process "
        "CPU the recorder adds per step (writer thread and Rerun's own threads); the loop "
        "omits policy and executor, so overhead_fraction is an upper bound",
    }


def camera_rate_hz() -> float:
    return load_robot_config("aloha_twin").twin.camera.rate_hz


def load_task_episode_s() -> float:
    """The fold task's time limit: the episode length start and finish are spread over."""
    return float(load_yaml(named_config("tasks", "fold")).get("episode_s", 25.0))


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _per_frame(world, cams: CameraSensors, rng, path: Path) -> dict:
    """Process CPU per recorded step, steps handed over at the control rate (50 Hz)."""
    records = [_advance(world, _step(world, cams, rng, i)) for i in range(FRAMES // 2)]
    records += [dataclasses.replace(r, step=r.step + len(records)) for r in records]
    rec = Recorder(path, images=EVERY_FRAME)
    rec.start(_meta(world))
    time.sleep(1.0)  # let the static part (meshes, layout) be written first
    c0, t0 = _cpu_s(), time.perf_counter()
    for r in records:
        rec.on_step(r)
        time.sleep(max(0.0, t0 + (r.step + 1) * CONTROL_DT - time.perf_counter()))
    rec.finish({"steps": len(records)})
    cpu = _cpu_s() - c0
    n = max(1, rec.status["written"])
    return {
        "cpu_ms": round(1e3 * cpu / n, 3),
        "wall_ms": round(1e3 * rec.writer.step_wall_s / n, 3),
        "thread_ms": round(1e3 * rec.writer.step_cpu_s / n, 3),
        "kb": round(path.stat().st_size / n / 1024, 1),
    }


def _overhead(world, cams: CameraSensors, rng, tmp: Path, rounds: int, steps: int) -> dict:
    """The same loop with and without the recorder, rounds interleaved."""
    out = {"bare_s": 0.0, "with_s": 0.0, "start_finish_s": 0.0, "steps": 0, "on_step": [],
           "pressure": 0}
    for r in range(rounds):
        out["bare_s"] += sum(_loop(world, cams, rng, steps, None, []))
        rec = Recorder(tmp / f"round{r}.rrd", images=EVERY_FRAME)
        t0 = time.perf_counter()
        rec.start(_meta(world))
        start = time.perf_counter() - t0
        out["with_s"] += sum(_loop(world, cams, rng, steps, rec, out["on_step"]))
        t0 = time.perf_counter()
        rec.finish({"steps": steps})
        out["start_finish_s"] += (start + time.perf_counter() - t0) / rounds
        out["steps"] += steps
        out["pressure"] += rec.status["light"] + rec.status["dropped"]
    return out


def _loop(world, cams: CameraSensors, rng, steps: int, recorder: Recorder | None,
          on_step: list[float]) -> list[float]:
    """`steps` control steps; returns each step's wall time."""
    times = []
    for step in range(steps):
        t0 = time.perf_counter()
        rec = _step(world, cams, rng, step)
        if recorder is not None:
            t1 = time.perf_counter()
            recorder.on_step(rec)
            on_step.append(time.perf_counter() - t1)
        _advance(world, rec)
        times.append(time.perf_counter() - t0)
    return times


def _advance(world, rec: StepRecord) -> StepRecord:
    world.set_targets(rec.q_command)
    world.advance(CONTROL_DT)
    return rec


def _meta(world) -> dict:
    return {
        "robot": "aloha_twin",
        "task": "fold",
        "policy": "bench",
        "seed": 0,
        "config": {},
        "control_dt": CONTROL_DT,
        "joint_names": default_joint_names(),
        "cameras": list(world.render_config.cameras),
        "model": world.model,
        "num_action_tokens": 24,
        "code_revision": "bench",
        "package_versions": {"rerun-sdk": "bench"},
    }


def _step(world, cams: CameraSensors, rng, step: int) -> StepRecord:
    t = world.time
    frames = {c: CameraFrame(*reading) for c, reading in cams.read().items()}
    q = world.qpos14()
    obs = Observation(t, q, world.qvel14(), frames)
    target = q + 0.002 * np.sin(step * 0.1)
    chunk = None
    c, replan = shipped_chunks()
    if step % replan == 0:  # a chunk's worth of data, as the shipped policy returns it
        routing = [
            {"layer": k,
             "selected": np.sort(rng.choice(c.num_action_tokens, c.k_selected, replace=False)),
             "experts": rng.integers(0, c.n_experts, c.k_selected),
             "n_general": c.n_general, "n_modality": c.n_modality}
            for k in c.routed_layers
        ]
        actions = np.repeat(target[None].astype(np.float32), c.horizon, axis=0)
        chunk = ChunkEvent(actions, step, step + 2, 0.03, routing)
    health = {
        f"{c}/{s}": {"state": "ok", "score": 1.0, "reason": ""}
        for c in frames for s in ("rgb", "depth")
    }
    return StepRecord(
        step=step, t=t, obs=obs, q_measured=q, q_policy=target, q_limited=target,
        q_command=target, z_mod=1, chunk=chunk, health=health, events=[],
        ground_truth=world.ground_truth(), subgoals={}, policy_input=None,
    )
