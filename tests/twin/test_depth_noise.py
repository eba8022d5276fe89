import numpy as np
import pytest

from twin.depth_noise import DepthNoise


def _scene(h=96, w=96):
    """A flat wall at 1.0 m with a box at 0.6 m in the middle, a dark patch, a far corner."""
    z = np.full((h, w), 1.0, np.float32)
    z[30:60, 30:60] = 0.6
    z[:10, :10] = 6.0  # beyond range
    rgb = np.full((h, w, 3), 180, np.uint8)
    rgb[70:90, 5:25] = 10  # dark surface
    return z, rgb


def test_unknown_model_and_bad_values():
    with pytest.raises(ValueError, match="unknown depth noise model"):
        DepthNoise("lidar")
    with pytest.raises(ValueError, match="probability"):
        DepthNoise("camera", edge_dropout=2.0)


def test_clean_is_identity():
    z, rgb = _scene()
    out = DepthNoise("clean").apply(z, np.random.default_rng(0), rgb)
    assert np.array_equal(out, z) and out is not z


def test_camera_model_range_holes_quantization():
    z, rgb = _scene()
    out = DepthNoise("camera", speckle_dropout=0.0).apply(z, np.random.default_rng(0), rgb)
    assert out.dtype == np.float32 and out.shape == z.shape
    assert (out[:10, :10] == 0).all()  # out of range: no reading
    valid = out > 0
    # Quantized to millimetres.
    assert np.allclose(out[valid] * 1000, np.round(out[valid] * 1000), atol=1e-3)
    # Holes concentrate on the box's edges and the dark patch, not the flat wall.
    edge = np.zeros_like(valid)
    edge[28:32, 30:60] = True
    assert (~valid[edge]).mean() > 0.3
    assert (~valid[72:88, 7:23]).mean() > 0.5
    assert (~valid[40:50, 70:90]).mean() < 0.05
    # Axial noise ~2 mm at 1 m, unbiased.
    wall = out[40:50, 70:90][valid[40:50, 70:90]]
    assert abs(wall.mean() - 1.0) < 0.002 and 0.0005 < wall.std() < 0.005


def test_pseudo_depth_is_dense_smooth_and_relative():
    z, _ = _scene()
    z[:10, :10] = 1.0
    out = DepthNoise("pseudo", scale_jitter=0.0, shift_jitter=0.0, blur_px=1).apply(
        z, np.random.default_rng(1)
    )
    assert (out > 0).all()
    rel = out / z - 1.0
    assert 0.02 < rel.std() < 0.1
    # Spatially correlated: neighbouring errors nearly equal (a smooth field, not white noise).
    assert np.corrcoef(rel[:, :-1].ravel(), rel[:, 1:].ravel())[0, 1] > 0.9


@pytest.mark.parametrize("model", ["camera", "pseudo"])
def test_seeded(model):
    z, rgb = _scene()
    n = DepthNoise(model)
    a = n.apply(z, np.random.default_rng(5), rgb)
    b = n.apply(z, np.random.default_rng(5), rgb)
    c = n.apply(z, np.random.default_rng(6), rgb)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_no_reading_is_exactly_the_camera_models_holes():
    z, rgb = _scene()
    noisy = DepthNoise("camera").apply(z, np.random.default_rng(5), rgb)
    holes = DepthNoise("camera").no_reading(z, np.random.default_rng(5), rgb)
    assert holes.dtype == bool and np.array_equal(holes, noisy == 0)
