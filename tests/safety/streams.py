"""Synthetic but realistic sensor streams for the monitor tests.

A bimanual robot moves smoothly (sinusoids well inside the joint and speed limits);
three 30 Hz cameras read at the 50 Hz control rate see a textured scene with a bright
block whose place follows the arm joints that move that camera, plus sensor noise;
the depth cameras see a table plane and a nearer block, with physical-camera noise
(about 1 mm) and a few per cent of holes; the wrist cameras have no reading on the lower
62 % of the image (their own fingers, too near), as in the twin. Frames carry the stamp
of their capture.
Faults come from the real injectors (stack.faults.camera), at the sensor boundary.
"""

from __future__ import annotations

import math

import numpy as np

from robots.aloha.interface import CameraFrame, Observation
from safety.config import SafetyConfig

CAMS = ("cam_high", "cam_left_wrist", "cam_right_wrist")
DT = 0.02
CAM_PERIOD = 1 / 30
LOWER = np.array([-3.1, -1.8, -1.7, -3.1, -1.7, -3.1, 0.0] * 2)
UPPER = np.array([3.1, 1.9, 1.6, 3.1, 2.2, 3.1, 1.0] * 2)
VMAX = np.array([3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 2.0] * 2)
MOTION = SafetyConfig().motion_joints


class Rig:
    def __init__(self, seed: int = 0, size: int = 224, moving: bool = True,
                 rgb_noise: float = 2.0, depth_noise: float = 0.001, holes: float = 0.03):
        rng = np.random.default_rng(seed)
        self.size, self.moving = size, moving
        self.rng = rng
        base = rng.integers(40, 200, (size // 8, size // 8, 3), dtype=np.uint8)
        self.background = np.kron(base, np.ones((8, 8, 1), dtype=np.uint8))
        # A bank of sensor-noise images (drawing fresh noise per frame would dominate the tests).
        self.rgb_noise = [rng.normal(0, rgb_noise, (size, size, 3)).astype(np.int16)
                          for _ in range(8)] if rgb_noise else None
        self.depth_noise = [rng.normal(0, depth_noise, (size, size)).astype(np.float32)
                            for _ in range(8)] if depth_noise else None
        self.holes = [rng.random((size, size)) < holes for _ in range(8)] if holes else None
        yy = np.linspace(0, 1, size, dtype=np.float32)[:, None]
        self.plane = 0.7 + 0.3 * yy + np.zeros((1, size), np.float32)
        self.phase = rng.uniform(0, 2 * math.pi, 14)
        self.faults: list = []
        self._frames: dict = {}

    def q(self, t: float) -> np.ndarray:
        if not self.moving:
            return np.zeros(14)
        q = 0.4 * np.sin(0.8 * t + self.phase)
        q[[6, 13]] = 0.5 + 0.4 * np.sin(1.1 * t + self.phase[[6, 13]])
        return q

    def _block_xy(self, cam: str, q: np.ndarray) -> tuple[int, int]:
        qq = q[MOTION[cam]]
        s = self.size
        x = int(s / 2 + 0.3 * s * math.tanh(qq.sum() / 2))
        y = int(s / 2 + 0.3 * s * math.tanh((qq[1::2].sum() - qq[::2].sum()) / 2))
        return x, y

    def render(self, cam: str, tick: int) -> tuple[np.ndarray, np.ndarray]:
        hit = self._frames.get(cam)
        if hit is not None and hit[0] == tick:  # the camera has not captured again yet
            return hit[1], hit[2]
        t = tick * CAM_PERIOD
        q = self.q(t)
        x, y = self._block_xy(cam, q)
        h = self.size // 8
        k = (tick + CAMS.index(cam) * 3) % 8
        rgb = self.background.copy()
        rgb[max(0, y - h):y + h, max(0, x - h):x + h] = (230, 200, 40)
        if self.rgb_noise is not None:
            rgb = np.clip(rgb.astype(np.int16) + self.rgb_noise[k], 0, 255).astype(np.uint8)
        depth = self.plane.copy()
        depth[max(0, y - h):y + h, max(0, x - h):x + h] -= 0.15
        if self.depth_noise is not None:
            depth += self.depth_noise[k]
        if self.holes is not None:
            depth[self.holes[k]] = 0.0
        if cam != "cam_high":  # a wrist camera's own fingers: nearer than the sensor reads
            depth[int(0.62 * self.size):] = 0.0
        rgb.flags.writeable = depth.flags.writeable = False  # as the twin's frames
        self._frames[cam] = (tick, rgb, depth)
        return rgb, depth

    def observe(self, step: int, qpos: np.ndarray | None = None) -> Observation:
        t = step * DT
        tick = math.floor(t / CAM_PERIOD + 1e-9)
        stamp = tick * CAM_PERIOD
        cams = {}
        for cam in CAMS:
            rgb, depth = self.render(cam, tick)
            rs, ds = stamp, stamp
            for f in self.faults:
                rgb, rs = f.apply(cam, "rgb", rgb, rs, t)
                depth, ds = f.apply(cam, "depth", depth, ds, t)
            cams[cam] = CameraFrame(rgb, rs, depth, ds)
        q = self.q(t) if qpos is None else qpos
        qvel = (self.q(t + 1e-3) - self.q(t)) / 1e-3
        return Observation(stamp=t, qpos=q, qvel=qvel, cams=cams)
