"""The World: one task's MuJoCo scene, stepped in simulated time, in the twin's native units.

Native units: the 14-vector of DESIGN.md section 4, arm joints in radians, each gripper as
its finger opening in metres (`scene.GRIPPER_CLOSED` .. `scene.GRIPPER_OPEN`).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from . import scene, variation
from .render import DEFAULT_RENDER, CameraRenderer, RenderConfig
from .tasks import Expert, Task, TaskScore, make_task


class World:
    def __init__(
        self,
        task: Task,
        render: RenderConfig | None = DEFAULT_RENDER,
        physics_dt: float = 0.002,
        seed: int = 0,
        joint_ranges: Mapping[str, tuple[float, float]] | None = None,
        sleep: bool = False,
        scene_set: variation.SceneSet = variation.NONE,
    ):
        self.task = task
        self.physics_dt = float(physics_dt)
        self.joint_ranges = dict(joint_ranges) if joint_ranges else None
        self.spec = scene.build_spec(task.build, self.physics_dt, joint_ranges, sleep)
        variation.add_to_spec(self.spec, scene_set)
        self.model = self.spec.compile()
        # `none` binds nothing: its model is the drawing's, untouched at every reset.
        self._variation = (
            variation.SceneVariation(self.model, scene_set) if scene_set.varies else None
        )
        self.scene = variation.SceneDraw(scene_set.name)  # this episode's draw
        self.data = mujoco.MjData(self.model)
        self.joints = scene.JointMap(self.model)
        self.render_config = render
        self._renderer: CameraRenderer | None = None  # created on first render()
        self.task.bind(self.model, self.data)
        self.seed = seed
        self.episode = -1  # counts resets: an expert replans when it changes
        self.reset(seed)

    # --- episode -------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Arms at home, task objects randomized from `seed`, the scene drawn from its set;
        same seed -> same episode."""
        if seed is not None:
            self.seed = int(seed)
        self.episode += 1
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.joints.set_q14(m, d, scene.HOME_Q14)
        self.set_targets(scene.HOME_Q14)
        if self._variation is not None:  # its own stream: the task's draws stay the seed's
            self.scene = self._variation.apply(self.seed)
        self.task.reset(m, d, np.random.default_rng(self.seed))
        d.time = 0.0
        mujoco.mj_forward(m, d)
        self.task.update(m, d)

    @property
    def time(self) -> float:
        return float(self.data.time)

    # --- joints --------------------------------------------------------------------------
    def qpos14(self) -> np.ndarray:
        return self.data.qpos[self.joints.qpos].astype(np.float64)

    def qvel14(self) -> np.ndarray:
        return self.data.qvel[self.joints.qvel].astype(np.float64)

    def targets14(self) -> np.ndarray:
        """The present actuator targets as a 14-vector."""
        return self.data.ctrl[self.joints.ctrl].astype(np.float64)

    def set_targets(self, q14: np.ndarray) -> None:
        """Position targets for the actuators (native units), clipped to the ctrl ranges."""
        q = np.asarray(q14, dtype=np.float64)
        if q.shape != (14,):
            raise ValueError(f"targets have shape {q.shape}: give 14 values in joint-vector order")
        if not np.all(np.isfinite(q)):
            raise ValueError("targets contain NaN or Inf: give finite joint targets")
        q = np.clip(q, self.joints.ctrl_lo, self.joints.ctrl_hi)
        self.data.ctrl[self.joints.ctrl] = q
        self.data.ctrl[self.joints.mirror_ctrl] = -q[list(scene.GRIPPER_INDICES)]

    # --- time ----------------------------------------------------------------------------
    def steps_for(self, dt: float) -> int:
        n = round(dt / self.physics_dt)
        if n < 1 or not math.isclose(n * self.physics_dt, dt, rel_tol=1e-6, abs_tol=1e-9):
            raise ValueError(
                f"advance({dt!r}): give a positive multiple of physics_dt = {self.physics_dt} s"
            )
        return n

    def advance(self, dt: float, score: bool = True) -> None:
        """Step the physics for `dt` seconds (a multiple of physics_dt), then the scorer
        (`score=False`: not this time; a consumer that needs the score less often than it
        steps saves what the scorer costs, e.g. 60% of the fold's step)."""
        mujoco.mj_step(self.model, self.data, nstep=self.steps_for(dt))
        if score:
            self.task.update(self.model, self.data)

    # --- sensing and scoring -------------------------------------------------------------
    def renderer(self) -> CameraRenderer:
        if self.render_config is None:
            raise ValueError("this world was made with render=None: pass a RenderConfig to render")
        if self._renderer is None:
            self._renderer = CameraRenderer(self.model, self.render_config)
        return self._renderer

    def render(self) -> dict[str, tuple[np.ndarray | None, np.ndarray | None]]:
        """{cam: (rgb uint8[H,W,3], depth float32[H,W] metres)}, clean frames."""
        return self.renderer().render(self.data)

    def ground_truth(self) -> dict[str, np.ndarray]:
        m, d = self.model, self.data
        gt = {
            "robot/qpos14": self.qpos14(),
            "bodies/xpos": d.xpos.copy(),
            "bodies/xquat": d.xquat.copy(),
        }
        gt.update(self.task.ground_truth(m, d))
        return gt

    def scene_digest(self) -> str:
        """16 hex digits of the SHA-256 of the compiled scene's MJCF (arms, task objects,
        physics; no file paths): two worlds with the same digest simulate the same scene,
        so data made in one stays valid in the other. Textures given as pixels (the scene
        variation's generated ones) have no MJCF form: their pixels are hashed beside it."""
        spec, pixels = self.spec, hashlib.sha256()
        if any(len(t.data) for t in spec.textures):
            spec = spec.copy()
            for t in spec.textures:
                if len(t.data):
                    pixels.update(t.name.encode() + bytes(t.data))
                    t.data, t.builtin = b"", mujoco.mjtBuiltin.mjBUILTIN_FLAT
            spec.compile()
            return hashlib.sha256(spec.to_xml().encode() + pixels.digest()).hexdigest()[:16]
        return hashlib.sha256(spec.to_xml().encode()).hexdigest()[:16]

    def body_names(self) -> list[str]:
        """Names of the rows of ground_truth()["bodies/xpos"]."""
        return [self.model.body(i).name for i in range(self.model.nbody)]

    def score(self) -> TaskScore:
        return self.task.score()

    def variation(self) -> dict[str, float | str]:
        """What this episode's reset drew (the task's record; {} if it keeps none)."""
        return self.task.variation()

    def expert(self) -> Expert:
        return self.task.expert(self)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make_world(
    task: str = "fold",
    params: Any = None,
    render: RenderConfig | None = DEFAULT_RENDER,
    physics_dt: float = 0.002,
    seed: int = 0,
    joint_ranges: Mapping[str, tuple[float, float]] | None = None,
    sleep: bool = False,
    scene_set: variation.SceneSet = variation.NONE,
) -> World:
    """A World for a registered task (`twin.tasks.names()`); params None = the task defaults;
    `sleep`: still objects sleep (MuJoCo's sleeping islands, scene.py); `scene_set`: the
    lights, table and camera poses drawn at each reset (twin/variation.py)."""
    return World(
        make_task(task, params), render, physics_dt, seed, joint_ranges, sleep, scene_set
    )
