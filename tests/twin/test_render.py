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


def test_the_cameras_asked_for_have_a_full_renders_pixels(pick_world):
    full = pick_world.render()
    some = pick_world.renderer().render(pick_world.data, ("cam_right_wrist", "cam_high"))
    assert list(some) == ["cam_right_wrist", "cam_high"]
    for cam, (rgb, depth) in some.items():
        np.testing.assert_array_equal(rgb, full[cam][0])
        np.testing.assert_array_equal(depth, full[cam][1])


def test_a_render_thread_draws_a_copy_of_the_state_with_noised_depth(pick_world):
    """Frames drawn on their own thread (own GL context) from the state as it was at
    capture: stepping on after the capture does not change them; depth is noised."""
    import threading

    from twin.depth_noise import DepthNoise
    from twin.render_thread import RenderThread

    got, done = {}, threading.Event()

    def deliver(cam, rgb, depth, stamp):
        got[cam] = (rgb, depth, stamp)
        done.set()

    cfg = twin.RenderConfig(width=64, height=64, cameras=twin.CAMERAS, depth=True)
    worker = RenderThread(pick_world.model, pick_world.data, cfg, deliver,
                          noise=DepthNoise(model="camera"), seed=3).start()
    try:
        clean = twin.CameraRenderer(pick_world.model, cfg).render(pick_world.data, ("cam_high",))
        worker.capture(1.5, ("cam_high", "cam_low"))  # cam_low: not rendered
        pick_world.advance(0.2)  # the physics goes on; the frame shows the captured state
        assert done.wait(30.0), worker.error
    finally:
        worker.stop()
    rgb, depth, stamp = got["cam_high"]
    assert list(got) == ["cam_high"] and stamp == 1.5
    np.testing.assert_array_equal(rgb, clean["cam_high"][0])
    assert depth.shape == (64, 64) and not np.array_equal(depth, clean["cam_high"][1])
