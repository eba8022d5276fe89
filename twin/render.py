"""Headless RGB + depth rendering of the twin's cameras.

One OpenGL context and one MjrContext live for the renderer's lifetime (never re-created per
frame). Per frame the scene is built once (`mjv_updateScene`) and only the camera is moved
for the other views (`mjv_updateCamera`); each view is drawn once and its colour and depth
buffers are read back together, so RGB + depth costs one draw per camera.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dataclasses import dataclass  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from .scene import CAMERAS  # noqa: E402


@dataclass(frozen=True)
class RenderConfig:
    width: int = 224
    height: int = 224
    cameras: tuple[str, ...] = CAMERAS
    rgb: bool = True
    depth: bool = True

    def __post_init__(self):
        for v, name in ((self.width, "width"), (self.height, "height")):
            if not (isinstance(v, int) and 8 <= v <= 1280):
                raise ValueError(
                    f"render {name} = {v!r}: give an integer between 8 and 1280 pixels"
                )
        if not (self.rgb or self.depth):
            raise ValueError("render config asks for neither rgb nor depth: enable at least one")


DEFAULT_RENDER = RenderConfig()


class CameraRenderer:
    """Renders the configured cameras of one model; `render(data)` -> {cam: (rgb, depth)}."""

    def __init__(self, model: mujoco.MjModel, config: RenderConfig = DEFAULT_RENDER):
        self.model = model
        self.config = config
        w, h = config.width, config.height
        if w > model.vis.global_.offwidth or h > model.vis.global_.offheight:
            raise ValueError(
                f"render size {w}x{h} exceeds the model's offscreen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}: render smaller"
            )
        self._cam_ids = []
        for cam in config.cameras:
            cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, cam)
            if cid < 0:
                raise ValueError(f"unknown camera {cam!r}: the twin has {', '.join(CAMERAS)}")
            self._cam_ids.append(cid)
        self._gl = mujoco.GLContext(w, h)
        self._gl.make_current()
        self._scene = mujoco.MjvScene(model, maxgeom=2000)
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._opt = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._viewport = mujoco.MjrRect(0, 0, w, h)
        self._rgb = np.empty((h, w, 3), dtype=np.uint8)
        self._zbuf = np.empty((h, w), dtype=np.float32)
        extent = model.stat.extent
        self.near = float(model.vis.map.znear * extent)
        self.far = float(model.vis.map.zfar * extent)

    def render(
        self, data: mujoco.MjData, cameras: tuple[str, ...] | None = None
    ) -> dict[str, tuple[np.ndarray | None, np.ndarray | None]]:
        """Clean frames: rgb uint8[H,W,3] and depth float32[H,W] in metres (z along the optical
        axis; the far plane, 5 m, where nothing is hit). Disabled streams are None.
        `cameras`: only these (the same pixels as a full render gives them)."""
        names = self.config.cameras
        if cameras is None:
            return {cam: self._view(data, i, first=(i == 0)) for i, cam in enumerate(names)}
        self._cam.fixedcamid = self._cam_ids[0]  # the scene as a full render builds it
        self._scene_from(data)
        return {cam: self._view(data, self._index(cam), first=False) for cam in cameras}

    def render_camera(
        self, data: mujoco.MjData, cam: str
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """One camera's clean frames, the same pixels as `render` gives for it."""
        i = self._index(cam)
        if i > 0:  # the scene as `render` builds it (from the first view), then this camera
            self._cam.fixedcamid = self._cam_ids[0]
            self._scene_from(data)
        return self._view(data, i, first=i == 0)

    def _index(self, cam: str) -> int:
        try:
            return self.config.cameras.index(cam)
        except ValueError:
            raise ValueError(
                f"camera {cam!r} is not rendered: this renderer has "
                f"{', '.join(self.config.cameras)}"
            ) from None

    def _view(
        self, data: mujoco.MjData, i: int, first: bool
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        self._gl.make_current()
        want_rgb, want_depth = self.config.rgb, self.config.depth
        self._cam.fixedcamid = self._cam_ids[i]
        if first:
            self._scene_from(data)
        else:
            mujoco.mjv_updateCamera(self.model, data, self._cam, self._scene)
        mujoco.mjr_render(self._viewport, self._scene, self._con)
        mujoco.mjr_readPixels(
            self._rgb if want_rgb else None,
            self._zbuf if want_depth else None,
            self._viewport,
            self._con,
        )
        rgb = np.flipud(self._rgb).copy() if want_rgb else None
        depth = self._linear_depth(np.flipud(self._zbuf)) if want_depth else None
        return rgb, depth

    def _scene_from(self, data: mujoco.MjData) -> None:
        mujoco.mjv_updateScene(
            self.model,
            data,
            self._opt,
            self._pert,
            self._cam,
            mujoco.mjtCatBit.mjCAT_ALL,
            self._scene,
        )

    def _linear_depth(self, z: np.ndarray) -> np.ndarray:
        # OpenGL's non-linear [0, 1] depth buffer -> metres along the optical axis.
        near, far = self.near, self.far
        return (near / (1.0 - z * (1.0 - near / far))).astype(np.float32)

    def close(self) -> None:
        if self._gl is not None:
            self._con.free()
            self._gl.free()
            self._gl = None

    def __del__(self):
        # At interpreter shutdown the GL library (and contextlib itself) may be gone.
        try:  # noqa: SIM105 - not contextlib.suppress: the module may be gone by then
            self.close()
        except Exception:
            pass
