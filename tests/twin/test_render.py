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


def test_a_render_thread_draws_a_copy_of_the_state_through_its_finish_hook(pick_world):
    """Frames drawn on their own thread (own GL context) from the state as it was at
    capture: stepping on after the capture does not change them; each camera passes the
    consumer's finish hook (here its depth noise) with the capture's tick."""
    import threading

    from twin.depth_noise import DepthNoise
    from twin.render_thread import RenderThread

    got, done, noise = {}, threading.Event(), DepthNoise(model="camera")

    def finish(cam, tick, rgb, depth):
        return rgb, noise.apply(depth, np.random.default_rng([3, tick]), rgb)

    def deliver(frames, stamp, tick):
        got.update(frames=frames, stamp=stamp, tick=tick)
        done.set()

    cfg = twin.RenderConfig(width=64, height=64, cameras=twin.CAMERAS, depth=True)
    worker = RenderThread(pick_world.model, pick_world.data, cfg, deliver, finish=finish).start()
    try:
        clean = twin.CameraRenderer(pick_world.model, cfg).render(pick_world.data, ("cam_high",))
        assert not worker.capture(1.5, ("cam_low",))  # not rendered here: nothing taken
        assert worker.capture(1.5, ("cam_high", "cam_low"), tick=45)
        pick_world.advance(0.2)  # the physics goes on; the frame shows the captured state
        assert done.wait(30.0), worker.error
    finally:
        worker.stop()
    rgb, depth = got["frames"]["cam_high"]
    assert list(got["frames"]) == ["cam_high"] and (got["stamp"], got["tick"]) == (1.5, 45)
    np.testing.assert_array_equal(rgb, clean["cam_high"][0])
    want = noise.apply(clean["cam_high"][1], np.random.default_rng([3, 45]), rgb)
    np.testing.assert_array_equal(depth, want)


def test_a_busy_render_thread_draws_the_newest_capture(pick_world):
    """Newest wins: captures taken while one is waiting replace it (skipped, and its
    consumer told which), so the thread never queues frames behind a slow draw; the
    newest draws the cameras of those it replaced too (no camera asked for is lost)."""
    import threading

    from twin.render_thread import RenderThread

    gate, drawn, skipped = threading.Event(), [], []

    def finish(cam, tick, rgb, depth):
        gate.wait(30.0)  # hold the first drawing until every capture is in
        return rgb, depth

    cams = ("cam_high", "cam_left_wrist")
    cfg = twin.RenderConfig(width=32, height=32, cameras=cams, depth=False)
    worker = RenderThread(pick_world.model, pick_world.data, cfg,
                          lambda frames, stamp, tick: drawn.append((tick, tuple(frames))),
                          finish=finish, skipped=skipped.append).start()
    try:
        worker.capture(0.0, ("cam_high",), tick=0)
        for _ in range(600):  # until the thread has taken the first job
            if worker.busy:
                break
            threading.Event().wait(0.05)
        worker.capture(1 / 30, ("cam_high",), tick=1)
        worker.capture(2 / 30, ("cam_left_wrist",), tick=2)
        worker.capture(3 / 30, ("cam_left_wrist",), tick=3)
        gate.set()
        assert worker.idle(30.0), worker.error
    finally:
        worker.stop()
    assert drawn == [(0, ("cam_high",)), (3, cams)]
    assert skipped == [1, 2] and worker.skipped == 2
