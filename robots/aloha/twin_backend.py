"""The twin behind the Robot interface: the one place that adapts twin/ to the stack.

Units: twin/ speaks its native units (grippers as finger opening in metres); this backend
maps them to the stack's (grippers normalized, 0 closed, 1 open) with the description's
`grippers.twin` mapping, in both directions, and builds the world with the description's
joint ranges so that twin and real robot share one set of limits.

Time: the twin runs on simulated time. `now()` is the world's clock; nothing moves until
`advance(dt)` steps the physics. Camera frames come through the twin's sensor layer with
their capture stamps; camera faults are added there (`add_fault`), as on a real robot.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from robots.aloha.config import RobotConfig
from robots.aloha.description import (
    GRIPPER_INDEX,
    AlohaDescription,
    check_command,
    load_description,
)
from robots.aloha.errors import RobotError
from robots.aloha.interface import CameraFrame, LinkHealth, Observation

BACKEND = "twin"  # the description's gripper mapping for this backend


class TwinBackend:
    def __init__(
        self,
        cfg: RobotConfig | None = None,
        task: str = "fold",
        params: Any = None,
        seed: int = 0,
        description: AlohaDescription | None = None,
        scene_set: Any = None,
    ):
        """`scene_set`: the twin.variation.SceneSet that `cfg.twin.scene` names (the stack
        reads it from configs/scenes.yaml); None is the set `none`."""
        self.cfg = cfg or RobotConfig(backend="twin")
        self.twin_cfg = self.cfg.twin
        named = scene_set.name if scene_set is not None else "none"
        if named != self.twin_cfg.scene:
            raise ValueError(
                f"aloha_twin: twin.scene is {self.twin_cfg.scene!r} but the scene set given "
                f"is {named!r}: pass the set the config names"
            )
        self.scene_set = scene_set
        self.description = description or load_description(self.cfg.description or None)
        self.task_name, self.params, self.seed = task, params, int(seed)
        self.cameras = tuple(self.cfg.cameras)
        self.period = 1.0 / self.cfg.control_hz
        steps = self.period / self.twin_cfg.physics_dt
        if not math.isclose(steps, round(steps), rel_tol=1e-6) or round(steps) < 1:
            raise RobotError(
                f"aloha_twin: the control period {self.period:g} s is not a multiple of "
                f"twin.physics_dt = {self.twin_cfg.physics_dt:g} s: change control_hz or physics_dt"
            )
        self.world = None
        self.sensors = None
        self._faults: list[Any] = []
        self._grip_target: np.ndarray | None = None  # last commanded grippers (stack units)
        self._closed = False

    # ---- life cycle -----------------------------------------------------------------------

    def connect(self) -> None:
        """Build the world (task, seed, description's ranges) and its sensor layer."""
        if self.world is not None:
            return
        if self._closed:
            raise RobotError("aloha_twin: this backend was closed: make a new one")
        import twin
        from twin.variation import NONE

        cam = self.twin_cfg.camera
        render = twin.RenderConfig(
            width=cam.width, height=cam.height, cameras=self.cameras, rgb=True, depth=cam.depth
        )
        try:
            self.world = twin.make_world(
                self.task_name,
                self.params,
                render=render,
                physics_dt=self.twin_cfg.physics_dt,
                seed=self.seed,
                joint_ranges=self.description.native_ranges(BACKEND),
                sleep=self.twin_cfg.sleep,
                scene_set=self.scene_set or NONE,
            )
        except ValueError as e:
            raise RobotError(f"aloha_twin: {e}") from None
        self._make_sensors()

    def reset(self, seed: int) -> None:
        """A new episode in the same world: objects re-randomized, sensors re-seeded."""
        self._require_world()
        self.seed = int(seed)
        self.world.reset(self.seed)
        self._grip_target = None
        self.sensors.reset(self.seed)  # faults stay installed

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.sensors is not None:
            self.sensors.close()
        if self.world is not None:
            self.world.close()
        self.world = self.sensors = None

    def _make_sensors(self) -> None:
        from twin.depth_noise import DepthNoise
        from twin.sensors import CameraSensors

        noise_cfg = self.twin_cfg.depth_noise
        try:
            noise = DepthNoise(model=noise_cfg.model, **noise_cfg.params)
        except (TypeError, ValueError) as e:
            raise RobotError(f"aloha_twin: twin.depth_noise: {e}") from None
        cam = self.twin_cfg.camera
        self.sensors = CameraSensors(
            self.world, noise=noise, rate_hz=cam.rate_hz, seed=self.seed, own_thread=cam.own_thread
        )
        for fault in self._faults:
            self.sensors.add_fault(fault)

    # ---- the Robot interface ----------------------------------------------------------------

    def read(self) -> Observation:
        w = self._require_world()
        qpos, qvel = self.joints()
        frames = self.sensors.read(w.time, lazy=True)  # pixels made when a reader asks
        cams = {}
        for cam in self.cameras:
            rgb, rgb_t, depth, depth_t = frames.get(cam, (None, math.nan, None, math.nan))
            cams[cam] = CameraFrame(rgb, rgb_t, depth, depth_t)
        return Observation(stamp=w.time, qpos=qpos, qvel=qvel, cams=cams)

    def joints(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities in stack units, without rendering a frame (the
        emulated robot's servos read these at the bus rate)."""
        w, d = self._require_world(), self.description
        qpos = d.from_native(w.qpos14(), BACKEND)
        gi = list(GRIPPER_INDEX)
        qpos[gi] = np.clip(qpos[gi], 0.0, 1.0)  # contact can push a finger a hair past its stop
        return qpos, d.velocity_from_native(w.qvel14(), BACKEND)

    def command(self, q: np.ndarray) -> None:
        """14 targets in stack units: checked, clipped to the ranges, grippers to metres."""
        w, d = self._require_world(), self.description
        q = np.clip(check_command(q), d.lo, d.hi)
        self._grip_target = q[list(GRIPPER_INDEX)].copy()
        w.set_targets(d.to_native(q, BACKEND))

    def hold(self) -> None:
        """Arms hold where they are; grippers keep their last target, so a grasp keeps its
        grip (a position-controlled finger pressed on an object only squeezes while its
        target is past the contact)."""
        w, d = self._require_world(), self.description
        q = d.from_native(w.qpos14(), BACKEND)
        gi = list(GRIPPER_INDEX)
        if self._grip_target is not None:
            q[gi] = self._grip_target
        w.set_targets(d.to_native(np.clip(q, d.lo, d.hi), BACKEND))

    def link(self) -> LinkHealth:
        if self.world is None:
            return LinkHealth(False, math.inf, "closed" if self._closed else "not connected")
        return LinkHealth(True, 0.0, "simulated")

    def now(self) -> float:
        return self._require_world().time

    # ---- the twin's extras --------------------------------------------------------------------

    @property
    def twin(self) -> TwinBackend:
        """The twin's extras (advance, score, ground truth, camera faults): this backend."""
        return self

    def advance(self, dt: float, score: bool = True) -> None:
        """Step the simulation by dt seconds (a multiple of physics_dt): the sim clock;
        `score=False` skips the task's scorer this time (World.advance)."""
        try:
            self._require_world().advance(dt, score=score)
        except ValueError as e:
            raise RobotError(f"aloha_twin: {e}") from None

    def render_thread(self, cameras: tuple[str, ...], size: int, depth: bool, deliver,
                      seed: int = 0):
        """The twin's cameras drawn on a thread of their own from copies of the state
        (twin.render_thread.RenderThread, not started; `capture(stamp, cameras)` on the
        thread that steps), depth noised with this config's `twin.depth_noise`, one
        generator per (seed, camera, capture): for a consumer on the wall clock (the
        emulated robot's cameras). `deliver(camera, rgb, depth, stamp)` once per camera."""
        import twin
        from twin.depth_noise import DepthNoise
        from twin.render_thread import RenderThread

        self._require_world()
        noise_cfg = self.twin_cfg.depth_noise
        try:
            noise = DepthNoise(model=noise_cfg.model, **noise_cfg.params)
            config = twin.RenderConfig(width=size, height=size, cameras=tuple(cameras),
                                       rgb=True, depth=depth)
        except (TypeError, ValueError) as e:
            raise RobotError(f"aloha_twin: cameras: {e}") from None

        def finish(cam, tick, rgb, d):
            if d is not None:
                d = noise.apply_to_frame(d, rgb, seed, config.cameras.index(cam), tick)
            return rgb, d

        def publish(frames, stamp, tick):
            for cam, (rgb, d) in frames.items():
                deliver(cam, rgb, d, stamp)

        return RenderThread(self.world.model, self.world.data, config, publish, finish=finish)

    def add_fault(self, fault: Any) -> None:
        """A camera fault at the sensor boundary (any object with the twin's fault `.apply`)."""
        self._faults.append(fault)
        if self.sensors is not None:
            self.sensors.add_fault(fault)

    def plan_frames(self, due) -> bool:
        """Which cameras the camera thread draws at a capture (twin.sensors `plan`); True
        when the cameras have that thread (robot.twin.camera.own_thread)."""
        self._require_world()
        self.sensors.plan(due)
        return self.twin_cfg.camera.own_thread

    def camera_stats(self) -> dict[str, int]:
        return self.sensors.stats() if self.sensors is not None else {}

    def score(self):
        return self._require_world().score()

    def ground_truth(self) -> dict[str, np.ndarray]:
        return self._require_world().ground_truth()

    def variation(self) -> dict[str, float | str]:
        return self._require_world().variation()

    def scene(self) -> dict[str, Any]:
        """This episode's scene draw (twin/variation.py), for summary.json and datasets."""
        return self._require_world().scene.as_dict()

    @property
    def prompt(self) -> str:
        return self._require_world().task.prompt

    def scripted_policy(self) -> ScriptedPolicy:
        w = self._require_world()
        return ScriptedPolicy(
            w.expert(), self.description, self.twin_cfg.scripted_horizon, self.period, self.cameras
        )

    def kinematics_model(self):
        return kinematics_model(self.description)

    def scene_digest(self) -> str:
        """The twin scene's fingerprint (`twin.World.scene_digest`): datasets record it."""
        return self._require_world().scene_digest()

    def _require_world(self):
        if self.world is None:
            raise RobotError("aloha_twin: not connected: call connect() first")
        return self.world


class ScriptedPolicy:
    """The twin's scripted expert with a policy's face (DESIGN.md section 8), in stack units.

    It reads the twin's ground truth, so it is an upper bound, not a deployable policy.
    """

    name = "scripted"
    supports_guidance = False
    image_size = None  # takes any image size (it does not look at images)
    action_dim = state_dim = 14
    # It reads ground truth, not depth; but demonstrations record depth and drills judge
    # the depth monitors with it, so the stack watches depth as for any policy.
    uses_depth = True
    num_action_tokens = capacity_ratio = None  # no CoRE layers

    def __init__(
        self,
        expert,
        description: AlohaDescription,
        horizon: int,
        dt: float,
        cameras: tuple[str, ...],
    ):
        self.expert = expert
        self.description = description
        self.horizon = int(horizon) + 1  # rows of a chunk (H + 1), as on every policy face
        self.dt = float(dt)
        self.cameras = tuple(cameras)
        self.expert.reset()

    def reset(self) -> None:
        self.expert.reset()

    def infer(self, obs: dict, z_mod: int = 1, seed: int = 0, guide=None) -> dict[str, Any]:
        """{"actions": float32[H+1, 14]}: targets for t_now ... t_now + H*dt, stack units."""
        out = self.expert.infer(obs, horizon=self.horizon, dt=self.dt)
        a = np.asarray(out["actions"], dtype=np.float64)
        if a.shape != (self.horizon, 14) or not np.all(np.isfinite(a)):
            raise ValueError(
                f"the twin's expert returned actions of shape {a.shape} (finite: "
                f"{bool(np.all(np.isfinite(a)))}), expected ({self.horizon}, 14) finite"
            )
        a = self.description.from_native(a, BACKEND)
        gi = list(GRIPPER_INDEX)
        a[:, gi] = np.clip(a[:, gi], 0.0, 1.0)
        return {"actions": a.astype(np.float32), "routing": []}


def kinematics_model(description: AlohaDescription | None = None):
    """The arms + table MuJoCo model built with the description's ranges (no task objects):
    what the executor's IK/collision limits use, and what check.py verifies as built."""
    desc = description or load_description()
    ranges = tuple(sorted(desc.native_ranges(BACKEND).items()))
    return _arms_model(ranges)


@lru_cache(maxsize=4)
def _arms_model(ranges: tuple[tuple[str, tuple[float, float]], ...]):
    import twin

    return twin.arms_model(joint_ranges=dict(ranges))
