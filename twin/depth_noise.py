"""Depth noise models: what a depth stream looks like coming from a real sensor.

- `clean`: the renderer's depth, unchanged.
- `camera`: a physical active-stereo / time-of-flight camera (RealSense, Orbbec): no reading
  outside its working range, holes at depth discontinuities (occlusion shadows), on dark
  (IR-absorbing) surfaces, more of them far away, small speckle dropouts, axial noise that
  grows with the square of distance, extra noise on edges, and quantized output (mm steps).
- `pseudo`: a monocular depth estimator run on the RGB frame (Depth Anything V2, as the paper
  trains on): it predicts inverse depth (disparity) known only up to an affine map, so each
  frame's disparity has a scale and a shift the consumer cannot know; it is smooth at low
  frequency but not right (a smooth relative error field); depth bleeds across object
  boundaries the image does not show (an RGB-guided filter: edges between like colours
  smear, edges between unlike colours survive); and appearance leaks into it (texture and
  contrast read as relief, dark and uniform regions pulled toward their context). Every
  pixel has a value; the result is turned back into metres-like depth (1 / disparity), so it
  reads like a metric frame whose per-frame calibration is a little off.

No reading is 0 (DESIGN.md section 4). Every random draw comes from the generator passed in,
so the same seed gives the same noisy frames. Image work is done with OpenCV.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MODELS = ("clean", "camera", "pseudo")


@dataclass(frozen=True)
class DepthNoise:
    model: str = "clean"
    # --- camera -------------------------------------------------------------------------
    min_range: float = 0.07  # m; closer than this: no reading (D405-like near limit)
    max_range: float = 3.0  # m; farther: no reading
    axial_noise: float = 0.002  # m, standard deviation at 1 m; grows as z^2
    quantization: float = 0.001  # m, output step
    edge_jump: float = 0.03  # relative depth jump (within 3x3) that makes an edge
    edge_width: int = 2  # px, how far holes and edge noise spread from an edge
    edge_dropout: float = 0.6  # probability an edge pixel has no reading
    edge_noise: float = 0.01  # m, extra noise on surviving edge pixels (flying pixels)
    dark_level: int = 35  # 0..255 luminance under which a surface is "dark"
    dark_dropout: float = 0.7
    far_dropout: float = 0.4  # hole probability at max_range, rising from 0 at half of it
    speckle_dropout: float = 0.01  # fraction of pixels lost in small blobs
    speckle_size: int = 4  # px, blob size
    # --- pseudo (all on disparity, 1 / depth: what the estimator predicts) ---------------
    relative_error: float = 0.04  # std of the smooth relative error field
    correlation: float = 0.2  # correlation length of that field, as a fraction of the width
    scale_jitter: float = 0.06  # std of the per-frame log scale the consumer cannot know
    shift_jitter: float = 0.04  # std of the per-frame shift, as a fraction of the median
    bleed_px: int = 3  # px, radius of the RGB-guided filter: how far depth bleeds
    bleed_eps: float = 0.001  # its regularizer (luminance^2): larger bleeds across more colour
    texture_relief: float = 0.15  # relative relief per unit of fine luminance contrast
    texture_px: float = 2.0  # px, the scale of the texture that leaks in as relief
    prior_pull: float = 0.3  # how far dark or uniform regions are pulled toward their context
    prior_dark: float = 0.2  # luminance (0..1) under which a region is dark
    prior_flat: float = 0.01  # local luminance contrast (std, 0..1) under which it is uniform
    prior_px: float = 0.1  # context scale, as a fraction of the width
    pseudo_min: float = 0.01  # m, the nearest the estimator says (the renderer's near plane)
    pseudo_max: float = 5.0  # m, the estimator's value where the scene is empty

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"unknown depth noise model {self.model!r}: use one of {MODELS}")
        if not 0 < self.min_range < self.max_range:
            raise ValueError("depth noise: give 0 < min_range < max_range (metres)")
        if not 0 < self.pseudo_min < self.pseudo_max:
            raise ValueError("depth noise: give 0 < pseudo_min < pseudo_max (metres)")
        if not (isinstance(self.bleed_px, int) and self.bleed_px >= 0):
            raise ValueError(f"depth noise bleed_px = {self.bleed_px!r}: give an integer >= 0")
        for name in ("bleed_eps", "texture_px", "prior_flat", "prior_px", "correlation"):
            if not getattr(self, name) > 0:
                raise ValueError(f"depth noise {name} must be positive")
        for name in ("relative_error", "scale_jitter", "shift_jitter", "texture_relief"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"depth noise {name} must be >= 0")
        if not 0.0 <= self.prior_pull <= 1.0:
            raise ValueError("depth noise prior_pull must be a fraction in [0, 1]")
        for name in ("edge_dropout", "dark_dropout", "far_dropout", "speckle_dropout"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"depth noise {name} must be a probability in [0, 1]")

    def apply(
        self, depth: np.ndarray, rng: np.random.Generator, rgb: np.ndarray | None = None
    ) -> np.ndarray:
        """A noisy copy of `depth` (float32 metres, 0 = no reading). `rgb` (uint8 HxWx3 of
        the same view) lets the camera model drop dark surfaces; the pseudo model needs it
        (it is estimated from the image)."""
        depth = np.asarray(depth, dtype=np.float32)
        if depth.ndim != 2:
            raise ValueError(f"depth has shape {depth.shape}: give an H x W array in metres")
        if self.model == "clean":
            return depth.copy()
        if self.model == "camera":
            return self._camera(depth, rng, rgb)
        if rgb is None:
            raise ValueError("pseudo depth is estimated from the RGB frame: pass rgb")
        return self._pseudo(depth, rng, rgb)

    def apply_to_frame(self, depth: np.ndarray, rgb: np.ndarray | None, seed: int,
                       camera: int, tick: int) -> np.ndarray:
        """`apply` with a camera frame's own generator, one per (seed, camera index,
        capture tick): the same noise however often, and on whichever thread, the frame is
        drawn."""
        return self.apply(depth, np.random.default_rng([seed, camera, tick]), rgb)

    def no_reading(
        self, z: np.ndarray, rng: np.random.Generator, rgb: np.ndarray | None = None
    ) -> np.ndarray:
        """Where the camera model returns no reading for the scene depth `z` (bool H x W):
        out of range, edges, dark surfaces, far pixels, speckle. On its own it gives
        hole-free depth (pseudo, rendered) the holes this camera would have."""
        z = np.asarray(z, dtype=np.float32)
        return self._holes(z, rng, rgb, self._edges(z))

    # --- models -------------------------------------------------------------------------
    def _edges(self, z: np.ndarray) -> np.ndarray:
        """A large depth range within a 3x3 neighbourhood, relative to the depth."""
        local_range = cv2.morphologyEx(z, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
        edge = (local_range > self.edge_jump * np.maximum(z, 1e-3)).astype(np.uint8)
        if self.edge_width > 1:
            edge = cv2.dilate(edge, np.ones((self.edge_width, self.edge_width), np.uint8))
        return edge.astype(bool)

    def _holes(self, z: np.ndarray, rng: np.random.Generator, rgb, edge: np.ndarray) -> np.ndarray:
        h, w = z.shape
        holes = (z < self.min_range) | (z > self.max_range)
        holes |= edge & (rng.random((h, w), dtype=np.float32) < self.edge_dropout)
        if rgb is not None:
            luminance = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
            holes |= (luminance < self.dark_level) & (rng.random((h, w)) < self.dark_dropout)
        p_far = self.far_dropout * np.clip((z / self.max_range - 0.5) * 2.0, 0.0, 1.0)
        holes |= rng.random((h, w)) < p_far
        if self.speckle_dropout > 0:
            s = max(1, self.speckle_size)
            coarse = rng.random((max(1, h // s), max(1, w // s))) < self.speckle_dropout
            holes |= (
                cv2.resize(coarse.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST) > 0
            )
        return holes

    def _camera(self, z: np.ndarray, rng: np.random.Generator, rgb) -> np.ndarray:
        h, w = z.shape
        edge = self._edges(z)
        holes = self._holes(z, rng, rgb, edge)
        sigma = self.axial_noise * z * z + np.where(edge, self.edge_noise, 0.0)
        noisy = z + sigma * rng.standard_normal((h, w))
        if self.quantization > 0:
            noisy = np.round(noisy / self.quantization) * self.quantization
        noisy[holes] = 0.0
        return noisy.astype(np.float32)

    def _pseudo(self, z: np.ndarray, rng: np.random.Generator, rgb: np.ndarray) -> np.ndarray:
        h, w = z.shape
        if rgb.shape[:2] != (h, w):
            raise ValueError(f"rgb {rgb.shape} and depth {z.shape} are not the same view")
        # Every draw first, in one order: the same generator gives the same frame.
        cells = max(2, round(1.0 / self.correlation))
        coarse = rng.standard_normal((cells + 1, cells + 1)).astype(np.float32)
        scale = float(np.exp(self.scale_jitter * rng.standard_normal()))
        shift = self.shift_jitter * float(rng.standard_normal())

        # Mixing (context, bleeding) is done on log disparity: a finger 4 cm from a wrist
        # camera has 25x the disparity of the table, and would swamp a linear mix.
        log_disp = -np.log(np.clip(z, self.pseudo_min, self.pseudo_max))
        lum = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY).astype(np.float32)
        lum /= 255.0
        # Where the image says little (dark, or no texture), the estimate is its context's:
        # a wide smoothing that still stops at the image's edges (a wide guided filter).
        context = _guided_filter(lum, log_disp, max(1, round(self.prior_px * w)), self.bleed_eps)
        fine_mean = cv2.GaussianBlur(lum, (0, 0), self.texture_px)
        fine_std = np.sqrt(np.maximum(
            cv2.GaussianBlur(lum * lum, (0, 0), self.texture_px) - fine_mean**2, 0.0))
        dark = np.clip(1.0 - lum / self.prior_dark, 0.0, 1.0)
        flat = np.clip(1.0 - fine_std / self.prior_flat, 0.0, 1.0)
        log_disp += self.prior_pull * np.maximum(dark, flat) * (context - log_disp)
        # Boundaries the image shows survive, the others smear (foreground into background).
        if self.bleed_px > 0:
            log_disp = _guided_filter(lum, log_disp, self.bleed_px, self.bleed_eps)
        disp = np.exp(log_disp)
        # Fine contrast read as shape: brighter texture comes nearer.
        disp *= 1.0 + self.texture_relief * (lum - fine_mean)
        # A smooth field of relative error: white noise on a coarse grid, upsampled bicubically.
        field = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
        field *= self.relative_error / max(float(field.std()), 1e-6)
        disp *= 1.0 + field
        # The affine ambiguity: a per-frame scale and shift of disparity, unknown downstream.
        disp = scale * disp + shift * float(np.median(disp))
        disp = np.clip(disp, 1.0 / self.pseudo_max, 1.0 / self.pseudo_min)
        return (1.0 / disp).astype(np.float32)


def _guided_filter(guide: np.ndarray, src: np.ndarray, radius: int, eps: float) -> np.ndarray:
    """He et al.'s guided filter: `src` smoothed over (2r+1)^2 windows, locally a linear
    function of `guide`, so it keeps the guide's edges and smooths across the rest."""
    k = (2 * radius + 1, 2 * radius + 1)

    def box(x: np.ndarray) -> np.ndarray:
        return cv2.boxFilter(x, -1, k, borderType=cv2.BORDER_REFLECT)

    m_i, m_p = box(guide), box(src)
    a = (box(guide * src) - m_i * m_p) / (box(guide * guide) - m_i * m_i + eps)
    b = m_p - a * m_i
    return box(a) * guide + box(b)
