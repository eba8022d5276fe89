"""Depth noise models: what a depth stream looks like coming from a real sensor.

- `clean`: the renderer's depth, unchanged.
- `camera`: a physical active-stereo / time-of-flight camera (RealSense, Orbbec): no reading
  outside its working range, holes at depth discontinuities (occlusion shadows), on dark
  (IR-absorbing) surfaces, more of them far away, small speckle dropouts, axial noise that
  grows with the square of distance, extra noise on edges, and quantized output (mm steps).
- `pseudo`: a monocular depth estimator (Depth Anything and the like): every pixel has a
  value, edges are smoothed, and the error is relative and spatially correlated (a smooth
  field over the image) with a per-frame scale and shift ambiguity.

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
    # --- pseudo -------------------------------------------------------------------------
    relative_error: float = 0.05  # std of the smooth relative error field
    correlation: float = 0.2  # correlation length of that field, as a fraction of the width
    scale_jitter: float = 0.05  # std of the per-frame scale error (relative)
    shift_jitter: float = 0.02  # m, std of the per-frame shift
    blur_px: int = 5  # edge smoothing kernel (odd, px)
    pseudo_max: float = 5.0  # m, the estimator's value where the scene is empty

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"unknown depth noise model {self.model!r}: use one of {MODELS}")
        if not 0 < self.min_range < self.max_range:
            raise ValueError("depth noise: give 0 < min_range < max_range (metres)")
        if self.blur_px < 1 or self.blur_px % 2 == 0:
            raise ValueError(f"depth noise blur_px = {self.blur_px}: give an odd number >= 1")
        for name in ("edge_dropout", "dark_dropout", "far_dropout", "speckle_dropout"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"depth noise {name} must be a probability in [0, 1]")

    def apply(
        self, depth: np.ndarray, rng: np.random.Generator, rgb: np.ndarray | None = None
    ) -> np.ndarray:
        """A noisy copy of `depth` (float32 metres, 0 = no reading). `rgb` (uint8 HxWx3 of
        the same view) lets the camera model drop dark surfaces."""
        depth = np.asarray(depth, dtype=np.float32)
        if depth.ndim != 2:
            raise ValueError(f"depth has shape {depth.shape}: give an H x W array in metres")
        if self.model == "clean":
            return depth.copy()
        if self.model == "camera":
            return self._camera(depth, rng, rgb)
        return self._pseudo(depth, rng)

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

    def _pseudo(self, z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        h, w = z.shape
        z = np.minimum(z, self.pseudo_max)
        # A smooth random field: white noise on a coarse grid, upsampled bicubically.
        cells = max(2, round(1.0 / max(self.correlation, 1e-3)))
        coarse = rng.standard_normal((cells + 1, cells + 1)).astype(np.float32)
        field = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
        field *= self.relative_error / max(float(field.std()), 1e-6)
        scale = 1.0 + self.scale_jitter * rng.standard_normal()
        shift = self.shift_jitter * rng.standard_normal()
        est = z * (1.0 + field) * scale + shift
        if self.blur_px > 1:
            est = cv2.GaussianBlur(est, (self.blur_px, self.blur_px), 0)
        return np.clip(est, 1e-3, None).astype(np.float32)
