import mujoco
import numpy as np
import pytest

import twin


def test_frames_shapes_dtypes_and_depth_in_metres(pick_world):
    frames = pick_world.render()
    assert set(frames) == set(twin.CAMERAS)
    for rgb, depth in frames.values():
        assert rgb.shape == (224, 224, 3) and rgb.dtype == np.uint8
        assert depth.shape == (224, 224) and depth.dtype == np.float32
        assert np.isfinite(depth).all()
        assert depth.min() >= 0.01 and depth.max() <= 5.01
        assert rgb.std() > 10  # not a blank image


def test_depth_matches_a_ray_cast(pick_world):
    """The centre pixel's depth equals the distance along the optical axis to the first
    surface, as MuJoCo's ray caster finds it."""
    m, d = pick_world.model, pick_world.data
    depth = pick_world.render()["cam_high"][1]
    cam = m.camera("cam_high").id
    pos, axis = d.cam_xpos[cam], -d.cam_xmat[cam].reshape(3, 3)[:, 2]
    geomid = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(m, d, pos, axis, None, 1, -1, geomid)
    h, w = depth.shape
    centre = depth[h // 2 - 1 : h // 2 + 1, w // 2 - 1 : w // 2 + 1].mean()
    assert 0.5 < dist < 1.5
    assert centre == pytest.approx(dist, abs=0.01)


def test_resolution_and_bad_config():
    w = twin.make_world(
        "pick_vegetables", render=twin.RenderConfig(width=64, height=48, depth=False)
    )
    rgb, depth = w.render()["cam_left_wrist"]
    assert rgb.shape == (48, 64, 3) and depth is None
    w.close()
    with pytest.raises(ValueError, match="width"):
        twin.RenderConfig(width=0)
    with pytest.raises(ValueError, match="unknown camera"):
        twin.CameraRenderer(twin.arms_model(), twin.RenderConfig(cameras=("cam_low",)))
