"""Run an executor against a chunk source and measure what it sent."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from stack.executor import Executor, ExecutorConfig
from stack.executor.robot import ARM


@dataclass
class Trace:
    commands: np.ndarray  # [T, 14]
    limited: np.ndarray
    policy: np.ndarray
    seams: list[int] = field(default_factory=list)  # steps at which a new chunk took over
    events: list = field(default_factory=list)
    nearest: np.ndarray = None  # [T] nearest live collision pair (m), NaN when none

    def rates(self, dt: float):
        """Per-step velocity, acceleration and jerk of the command, by finite differences."""
        q = self.commands
        v = np.diff(q, axis=0) / dt
        a = np.diff(q, 2, axis=0) / dt**2
        j = np.diff(q, 3, axis=0) / dt**3
        return v, a, j


def run(
    cfg: ExecutorConfig,
    desc,
    model,
    source,
    steps: int,
    delay: int = 3,
    usable_delay=None,
    q0=None,
    chunk_rows: int = 17,
) -> Trace:
    """`source(step, q_now) -> chunk` is called whenever the executor asks; the chunk is
    usable `delay` steps later (or `usable_delay(k)` for the k-th request)."""
    ex = Executor(cfg, desc, model, control_dt=0.02, chunk_rows=chunk_rows)
    q = np.array(desc.home if q0 is None else q0, float)
    ex.reset(q)
    out_c, out_l, out_p, near, events, seams = [], [], [], [], [], []
    pending = []
    k = 0
    for step in range(steps):
        if ex.wants_chunk(step):
            d = delay if usable_delay is None else usable_delay(k)
            ex.begin_request(step, delay)
            chunk = source(step, q)
            ex.add_chunk(chunk, step, step + d)
            pending.append(step + d)
            k += 1
        if step in pending:
            seams.append(step)
        r = ex.step(step, q)
        q = r.q_command
        out_c.append(r.q_command)
        out_l.append(r.q_limited)
        out_p.append(r.q_policy)
        near.append(r.nearest_m)
        events += r.events
    return Trace(np.array(out_c), np.array(out_l), np.array(out_p), seams, events, np.array(near))


class Distances:
    """Exact geom distances of the arms (fingers open), independent of the executor."""

    def __init__(self, model) -> None:
        self.m = model
        self.d = mujoco.MjData(model)
        names = [model.joint(j).name for j in range(model.njnt)]
        self.arm_adr = [
            model.jnt_qposadr[names.index(f"vx300s_{s}/{n}")]
            for s in ("left", "right")
            for n in ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")
        ]
        self.finger_adr = [model.jnt_qposadr[i] for i, n in enumerate(names) if "finger" in n]
        geoms = range(model.ngeom)

        def group(prefix):
            return [
                g for g in geoms if model.geom(g).name.startswith(prefix) and model.geom_contype[g]
            ]

        self.left, self.right = group("vx300s_left/"), group("vx300s_right/")
        self.table = [model.geom("table").id]

    def _set(self, q14) -> None:
        self.d.qpos[:] = 0
        self.d.qpos[self.arm_adr] = q14[ARM]
        for a in self.finger_adr:
            r = self.m.jnt_range[[j for j in range(self.m.njnt) if self.m.jnt_qposadr[j] == a][0]]
            self.d.qpos[a] = r[0] if abs(r[0]) > abs(r[1]) else r[1]
        mujoco.mj_kinematics(self.m, self.d)

    def arms(self, q14) -> float:
        self._set(q14)
        return min(
            mujoco.mj_geomDistance(self.m, self.d, a, b, 1.0, None)
            for a in self.left
            for b in self.right
        )

    def table_min(self, q14) -> float:
        """Nearest arm link to the table, shoulders excluded (they sit on it)."""
        self._set(q14)
        links = [
            g
            for g in self.left + self.right
            if not any(s in self.m.geom(g).name for s in ("1_base", "2_shoulder"))
        ]
        return min(
            mujoco.mj_geomDistance(self.m, self.d, g, self.table[0], 1.0, None) for g in links
        )
