"""`stack bench executor`: the cost of one executor step, and the strategies side by side.

`run()` times `Executor.step` (blend + mink limits + ruckig + guard) on the twin's arms
model with the shipped configs/executor.yaml, fed by a stochastic chunk source that
keeps the arms moving near the table (the arm-table collision rows are live, the
costly case). Figures are medians and 99th percentiles over a few thousand steps;
the machine's other load shows up in the p99, so compare runs on the same machine.

`compare_strategies()` runs each blending strategy on the same stochastic episodes
for a few inference delays and reports RMS jerk and the seams (see ExecutorStats).
Its default chunk source is synthetic (a seeded smooth task trajectory, each chunk a
fresh sample around it, as a flow policy gives); pass `policy=` and `task=` to run the
real run loop in the twin instead, which also reports success.
"""

from __future__ import annotations

import gc
import os
import time
from collections.abc import Callable

os.environ.setdefault("MUJOCO_GL", "egl")  # the twin comparison renders cameras, headless

import numpy as np  # noqa: E402

from stack.executor import Executor, load_executor_config  # noqa: E402
from stack.executor.config import ExecutorConfig  # noqa: E402

CONTROL_DT = 0.02
HORIZON = 17  # chunk length of core_tiny (H + 1)
STEPS = 3000
WARMUP = 100


def _setup(overrides: list[str] = ()):
    from robots.aloha.description import load_description
    from twin.scene import arms_model

    return load_executor_config(list(overrides)), load_description(), arms_model()


class SyntheticPolicy:
    """A stochastic chunk source: a smooth seeded task trajectory, each chunk a new
    sample of it (a random offset that grows along the chunk, plus small noise), as
    an untrained-but-not-crazy flow policy gives. It honors an RTC guide as an ideal
    guided sampler would: the sample is pulled toward the guide by its weights."""

    def __init__(self, desc, seed: int, spread: float = 0.15, horizon: int = HORIZON) -> None:
        self.horizon = horizon
        rng = np.random.default_rng(seed)
        self.home = np.asarray(desc.home, float)
        self.amp = rng.uniform(0.1, 0.4, 14) * np.r_[np.ones(6), 0.0, np.ones(6), 0.0]
        self.freq = rng.uniform(0.1, 0.35, 14)
        self.phase = rng.uniform(0, 2 * np.pi, 14)
        self.grip_period = rng.uniform(3.0, 6.0)
        self.spread = spread
        self.rng = np.random.default_rng(seed + 1)

    def reference(self, steps: np.ndarray) -> np.ndarray:
        t = steps[:, None] * CONTROL_DT
        q = self.home + self.amp * np.sin(2 * np.pi * self.freq * t + self.phase)
        q[:, [6, 13]] = (np.sin(2 * np.pi * t[:, 0] / self.grip_period) > 0)[:, None] * 1.0
        return q

    def chunk(self, step: int, guide: dict | None = None) -> np.ndarray:
        n = self.horizon
        ref = self.reference(np.arange(step, step + n))
        ramp = np.linspace(0.3, 1.0, n)[:, None]
        sample = ref + self.spread * (
            ramp * self.rng.normal(0, 1, 14) + 0.05 * self.rng.normal(0, 1, (n, 14))
        )
        if guide is not None:
            w = np.asarray(guide["weights"], float)[:, None]
            sample = sample + w * (np.asarray(guide["actions"], float) - sample)
        return sample.astype(np.float32)


def _drive(ex: Executor, policy: SyntheticPolicy, steps: int, delay: int, timer=None):
    ex.reset(policy.home)
    cmds = []
    for step in range(steps):
        if ex.wants_chunk(step):
            guide = ex.begin_request(step, delay)
            ex.add_chunk(policy.chunk(step, guide), step, step + delay)
        if timer is None:
            r = ex.step(step, policy.home)
        else:
            t0, c0 = time.perf_counter(), time.thread_time()
            r = ex.step(step, policy.home)
            timer.append((time.perf_counter() - t0, time.thread_time() - c0))
        cmds.append(r.q_command)
    return np.array(cmds)


def _stage_times(ex: Executor, policy: SyntheticPolicy, steps: int, delay: int) -> dict:
    """Each stage timed on its own, on the same inputs as the full step."""
    ex.reset(policy.home)
    t = {"blend": [], "limits": [], "smoothing": [], "guard": []}
    target, limited, command = np.zeros(14), np.zeros(14), np.zeros(14)
    clock = time.perf_counter
    for step in range(steps):
        if ex.wants_chunk(step):
            ex.add_chunk(policy.chunk(step, ex.begin_request(step, delay)), step, step + delay)
        t0 = clock()
        if not ex.blender.target(step, target):
            target[:] = policy.home
        t1 = clock()
        ex.limits.step(target, limited)
        t2 = clock()
        ex.smoother.step(limited, command)
        t3 = clock()
        ok = ex.guard.check(command).ok
        ex.guard.accept(command if ok else ex.guard.prev)
        t4 = clock()
        for k, a, b in (
            ("blend", t0, t1),
            ("limits", t1, t2),
            ("smoothing", t2, t3),
            ("guard", t3, t4),
        ):
            t[k].append(b - a)
    out = {}
    for k, v in t.items():
        ms = np.array(v[WARMUP:]) * 1e3
        out[f"{k}_ms_p50"] = round(float(np.median(ms)), 4)
        out[f"{k}_ms_p99"] = round(float(np.percentile(ms, 99)), 4)
    return out


def _percentiles(times: list[float]) -> tuple[float, float]:
    ms = np.array(times[WARMUP:]) * 1e3
    return round(float(np.median(ms)), 4), round(float(np.percentile(ms, 99)), 4)


def _wall_and_cpu(times: list[tuple[float, float]]) -> dict:
    wall, cpu = zip(*times, strict=True)
    w50, w99 = _percentiles(list(wall))
    c50, c99 = _percentiles(list(cpu))
    return {"wall": (w50, w99), "cpu": (c50, c99)}


def run() -> dict:
    cfg, desc, model = _setup()
    delay = round(0.1 / CONTROL_DT)
    figures: dict = {}
    gc.collect()
    for strategy in ("rtc", "open_loop", "temporal_ensemble"):
        c = ExecutorConfig(**{**cfg.__dict__, "strategy": strategy})
        ex = Executor(c, desc, model, CONTROL_DT, chunk_rows=HORIZON)
        times: list[tuple[float, float]] = []
        _drive(ex, SyntheticPolicy(desc, seed=0), STEPS, delay, times)
        f = _wall_and_cpu(times)
        (p50, p99), (c50, c99) = f["wall"], f["cpu"]
        if strategy == cfg.strategy:
            figures["step_ms_p50"], figures["step_ms_p99"] = p50, p99
            # CPU time of the step's own thread: what is left once other processes'
            # preemption (a shared, loaded machine) is taken out
            figures["step_cpu_ms_p50"], figures["step_cpu_ms_p99"] = c50, c99
            figures["strategy"] = strategy
        figures[f"{strategy}_step_ms_p50"], figures[f"{strategy}_step_ms_p99"] = p50, p99
        figures[f"{strategy}_step_cpu_ms_p99"] = c99
    ex = Executor(cfg, desc, model, CONTROL_DT, chunk_rows=HORIZON)
    figures.update(_stage_times(ex, SyntheticPolicy(desc, seed=0), STEPS, delay))
    live = _live_fraction(Executor(cfg, desc, model, CONTROL_DT, chunk_rows=HORIZON), desc)
    figures["collision_rows_live_fraction"] = live
    figures["steps"] = STEPS - WARMUP
    figures["note"] = "step_ms: wall clock (other load shows in p99); step_cpu_ms: thread CPU time"
    return figures


def _live_fraction(ex: Executor, desc) -> float:
    pol = SyntheticPolicy(desc, seed=0)
    ex.reset(pol.home)
    live = 0
    for step in range(500):
        if ex.wants_chunk(step):
            ex.add_chunk(pol.chunk(step, ex.begin_request(step, 5)), step, step + 5)
        live += not np.isnan(ex.step(step, pol.home).nearest_m)
    return round(live / 500, 3)


def compare_strategies(
    delays_s: tuple[float, ...] = (0.0, 0.1, 0.3),
    strategies: tuple[str, ...] = ("open_loop", "temporal_ensemble", "rtc"),
    episodes: int = 3,
    steps: int = 500,
    seed: int = 0,
    horizon: int = HORIZON,
    policy: str | None = None,
    task: str = "fold",
    overrides: list[str] = (),
    progress: Callable[[str], None] | None = None,
) -> list[dict]:
    """Each strategy on the same stochastic episodes, for each inference delay.

    Rows: strategy, delay_s, rms_jerk (rad/s^3, arm joints), max_seam_speed (rad/s of
    the command at a seam), max_seam_policy_jump (rad, the blended target's jump at a
    seam, before limits), max_speed, tracking_rms (rad, synthetic only: distance to the
    task trajectory) and, with the twin, success_rate. Medians over episodes except
    the max_* figures, which are maxima.
    """
    rows = []
    for delay_s in delays_s:
        for strategy in strategies:
            sets = [
                f"strategy={strategy}",
                f"latency.seconds={delay_s}",
                *overrides,
            ]
            if strategy == "temporal_ensemble":
                sets.append("replan=1")  # ACT queries every step
            if policy is None:
                per = [_synthetic_episode(sets, seed + e, steps, horizon) for e in range(episodes)]
            else:
                per = [_twin_episode(sets, policy, task, seed + e) for e in range(episodes)]
            row = {"strategy": strategy, "delay_s": delay_s, "episodes": episodes}
            if policy is None:
                row["horizon"] = horizon
            for key in per[0]:
                vals = [p[key] for p in per]
                row[key] = max(vals) if key.startswith("max_") else float(np.median(vals))
            rows.append(row)
            if progress:
                progress(f"{strategy} @ {delay_s}s: {row}")
    return rows


def _synthetic_episode(sets: list[str], seed: int, steps: int, horizon: int) -> dict:
    cfg, desc, model = _setup(sets)
    ex = Executor(cfg, desc, model, CONTROL_DT, chunk_rows=horizon)
    pol = SyntheticPolicy(desc, seed, horizon=horizon)
    delay = ex.latency.planned_steps
    cmds = _drive(ex, pol, steps, delay)
    s = ex.stats.summary()
    ref = pol.reference(np.arange(steps))
    arm = np.r_[0:6, 7:13]
    track = float(np.sqrt(np.mean((cmds[50:, arm] - ref[50:, arm]) ** 2)))
    return {
        "rms_jerk": s["rms_jerk"],
        "max_seam_speed": s["max_seam_speed"],
        "max_seam_policy_jump": s["max_seam_policy_jump"],
        "max_speed": s["max_speed"],
        "tracking_rms": round(track, 4),
        "guard_events": s["guard_events"],
    }


def _twin_episode(sets: list[str], policy: str, task: str, seed: int) -> dict:
    """One episode through the real run loop (stack.setup.assemble), recorded to a temporary
    folder; the executor's figures are read back from the recording."""
    import tempfile
    from pathlib import Path

    from stack.setup.assemble import prepare, run_one

    ctx = prepare(
        robot="aloha_twin",
        task=task,
        policy=policy,
        faults=[],
        overrides=[f"executor.{s}" for s in sets],
        depth=True,
        realtime=False,
    )
    with tempfile.TemporaryDirectory() as tmp:
        summary = run_one(ctx, seed, Path(tmp), record=True, progress_desc=None)
        audit = audit_recording(str(Path(tmp) / "episode.rrd"))
    return {
        "success": float(bool(summary.get("success"))),
        "score": float(summary.get("score", 0.0)),
        "rms_jerk": audit["rms_jerk"],
        "max_seam_speed": audit["max_arm_speed_at_seams"],
        "max_seam_policy_jump": audit["max_policy_jump_at_seams"],
        "max_speed": audit["max_arm_speed"],
        "limit_violations": float(summary.get("limit_violations", 0)),
    }


def audit_recording(path: str) -> dict:
    """What an episode's .rrd says the executor sent: ranges and arm speeds at every step,
    and at the seams (the steps at which a chunk was logged, i.e. became usable)."""
    from robots.aloha.description import load_description
    from stack.recorder import entities as E
    from stack.recorder.readback import Recording

    desc = load_description()
    rec = Recording(path)
    command = E.joints("command")
    q = np.array(rec.column(command, "Scalars:scalars"), float)
    steps = np.array(rec.steps(command, "Scalars:scalars"))
    chunk_steps = set(rec.steps(E.CHUNK, "Tensor:data"))
    arm = np.r_[0:6, 7:13]
    speed = np.abs(np.diff(q[:, arm], axis=0)) / CONTROL_DT  # row i: step i -> i + 1
    seam_rows = [i - 1 for i, s in enumerate(steps) if s in chunk_steps and i > 0]
    out_of_range = int(np.sum((q < desc.lo - 1e-9) | (q > desc.hi + 1e-9)))
    target = np.array(rec.column(E.joints("policy"), "Scalars:scalars"), float)
    jumps = np.abs(np.diff(target[:, arm], axis=0)).max(axis=1) if len(target) > 1 else [0.0]
    # seams after the first (the cold start jumps from the held pose to the first chunk)
    later = [i for i in seam_rows if i > min(seam_rows)] if seam_rows else []
    jerk = np.diff(q[:, arm], 3, axis=0) / CONTROL_DT**3
    return {
        "steps": len(q),
        "chunks": len(chunk_steps),
        "out_of_range_entries": out_of_range,
        "max_arm_speed": round(float(speed.max()), 4),
        "max_arm_speed_at_seams": round(float(speed[seam_rows].max()), 4) if seam_rows else 0.0,
        "max_policy_target_jump": round(float(np.max(jumps)), 4),  # rad/step, before limits
        "max_policy_jump_at_seams": round(float(np.max(np.asarray(jumps)[later])), 4)
        if later
        else 0.0,
        "rms_jerk": round(float(np.sqrt(np.mean(jerk**2))), 3) if len(jerk) else 0.0,
        "steps_over_pi": int(np.sum(speed.max(axis=1) >= np.pi)),
        "all_finite": bool(np.all(np.isfinite(q))),
    }


if __name__ == "__main__":
    import json
    import sys

    def say(m):
        print(m, file=sys.stderr, flush=True)

    if sys.argv[1:2] == ["compare"]:  # compare [HORIZON]: synthetic chunk source
        h = int(sys.argv[2]) if len(sys.argv) > 2 else HORIZON
        for r in compare_strategies(horizon=h, progress=say):
            print(json.dumps(r), flush=True)
    elif sys.argv[1:2] == ["compare-twin"]:  # compare-twin POLICY TASK [EPISODES]
        n = int(sys.argv[4]) if len(sys.argv) > 4 else 1
        rows = compare_strategies(policy=sys.argv[2], task=sys.argv[3], episodes=n, progress=say)
        for r in rows:
            print(json.dumps(r), flush=True)
    else:
        print(json.dumps(run()))
