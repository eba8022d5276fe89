"""Training samples: chunks, padding, units, stats, batch order."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from stack.data.dataset import complete_episodes, load_episode
from stack.errors import UserError
from stack.train.data import STD_FLOOR, BatchOrder, DemoData, Episode, kept_steps, seed_ranges
from tests.stack.train.conftest import CAMERAS, SIZE, STEPS, STRIDE


def open_data(root, horizon=6, cameras=tuple(CAMERAS), use_depth=True, stream="action"):
    return DemoData([root], cameras, SIZE, horizon, 14, 14, use_depth, stream)


def test_chunk_follows_the_frame_and_repeats_the_last_action(dataset):
    data = open_data(dataset)
    ep = load_episode(complete_episodes(dataset)[0])
    assert len(data) == 4 * STEPS // STRIDE
    b = data.batch(np.array([0, 1]))  # frames at steps 0 and 2 of the first episode
    np.testing.assert_array_equal(b["actions"][1].numpy(), ep["action"][2:8])
    np.testing.assert_array_equal(b["state"][1].numpy(), ep["state"][1])
    last = data.batch(np.array([STEPS // STRIDE - 1]))["actions"][0].numpy()  # step 22 of 24
    np.testing.assert_array_equal(last[:2], ep["action"][22:24])
    np.testing.assert_array_equal(last[2:], np.repeat(ep["action"][-1:], 4, axis=0))


def test_creeping_commands_are_cut_from_the_chunks(dataset):
    """A frame where the expert eases into a pose is labelled with what follows the ease;
    an exact stop is a wait and stays."""
    a = np.zeros((16, 14), dtype=np.float32)
    # moving 0.1 per step, creeping 0.001 per step at 3..6, standing still at 7..9, moving
    a[:12, 0] = [0.0, 0.1, 0.2, 0.201, 0.202, 0.203, 0.204, 0.204, 0.204, 0.204, 0.3, 0.4]
    a[12:, 0] = 0.4  # and still at the end
    a[:4, 13] = 1.0 - 0.01 * np.arange(4)  # a gripper creeping
    a[4:, 13] = 0.97
    kept = kept_steps(a, speed=2.5, fps=50.0)  # 0.05 per step
    np.testing.assert_array_equal(kept, [0, 1, 2, 7, 8, 9, 10, 11, 12, 13, 14, 15])
    np.testing.assert_array_equal(kept_steps(a, 0.0, 50.0), np.arange(16))  # 0 = keep all

    data = open_data(dataset, horizon=4)
    steps = np.array([2, 4, 8, 14], dtype=np.int32)
    ep = Episode(dataset, 0, "p", steps, None, None, np.zeros((4, 14), np.float32), a, kept)
    chunks = [data.chunk(ep, f)[:, 0].tolist() for f in range(4)]
    assert chunks[0] == pytest.approx([0.2, 0.204, 0.204, 0.204])  # the creep is gone
    assert chunks[1] == pytest.approx([0.204, 0.204, 0.204, 0.3])  # in it: the arrival's wait
    assert chunks[2] == pytest.approx([0.204, 0.204, 0.3, 0.4])  # the wait stays
    assert chunks[3] == pytest.approx([0.4, 0.4, 0.4, 0.4])  # the end holds
    # from the trainer: creep_speed is per second, the cut per step of the dataset's fps
    whole = open_data(dataset).episodes[0]
    speed = float(np.median(np.abs(np.diff(whole.actions, axis=0)).max(1))) * 50.0
    cut = DemoData([dataset], tuple(CAMERAS), SIZE, 6, 14, 14, True, creep_speed=speed)
    e = cut.episodes[0]
    np.testing.assert_array_equal(e.kept, kept_steps(e.actions, speed, cut.infos[0].fps))
    assert 1 < len(e.kept) < len(e.actions)
    assert len(cut) == len(open_data(dataset))  # every frame stays a sample


def test_images_stay_uint8_and_depth_is_metres_with_holes(dataset):
    b = open_data(dataset).batch(np.array([3]))
    assert b["images"]["cam_high"].dtype == torch.uint8
    assert b["images"]["cam_high"].shape == (1, SIZE, SIZE, 3)
    d = b["depth"]["cam_left_wrist"][0]
    assert d.dtype == torch.float32
    assert float(d[0, 0]) == 0.0  # the NaN hole stored as 0 mm stays "no reading"
    assert abs(float(d[-1, -1]) - 0.8) < 1e-3  # 800 mm -> 0.8 m
    assert bool(b["depth_valid"][0])
    assert b["prompt"] == ["fold the cloth"]
    assert "depth" not in open_data(dataset, use_depth=False).batch(np.array([3]))


def test_camera_subset_and_order_follow_the_policy(dataset):
    full = open_data(dataset).batch(np.array([5]))
    sub = open_data(dataset, cameras=("cam_right_wrist", "cam_high")).batch(np.array([5]))
    assert list(sub["images"]) == ["cam_right_wrist", "cam_high"]
    torch.testing.assert_close(sub["images"]["cam_high"], full["images"]["cam_high"])


def test_stats_come_from_the_data_and_are_floored(dataset):
    data = open_data(dataset, stream="target")
    eps = [load_episode(p) for p in complete_episodes(dataset)]
    acts = np.concatenate([e["target"] for e in eps])
    st = data.stats()
    np.testing.assert_allclose(st["actions"]["mean"], acts.mean(0), rtol=1e-5, atol=1e-6)
    assert min(st["state"]["std"]) >= STD_FLOOR
    assert data.describe()[0]["seed_ranges"] == [[100, 103]]
    # which commits made the episodes (a dataset grown over sessions, older ones unrecorded)
    assert data.describe()[0]["code_revisions"] == {"c0ffee": 2, "unrecorded": 2}


def test_batch_order_is_seeded_stateless_and_covers_each_epoch():
    a, b = BatchOrder(10, 4, seed=3), BatchOrder(10, 4, seed=3)
    first = np.concatenate([a.at(s) for s in range(5)])  # 20 samples = two epochs
    assert sorted(first[:10]) == list(range(10)) and sorted(first[10:]) == list(range(10))
    np.testing.assert_array_equal(b.at(3), a.at(3))  # any step, in any order
    assert not np.array_equal(BatchOrder(10, 4, seed=4).at(0), a.at(0))


def test_seed_ranges():
    assert seed_ranges([3, 4, 5, 9, 11, 12]) == [[3, 5], [9, 9], [11, 12]]


def test_mismatched_policy_is_one_clear_error(dataset):
    with pytest.raises(UserError, match="stores 32 px frames but the policy takes 96"):
        DemoData([dataset], tuple(CAMERAS), 96, 6, 14, 14, True)
    with pytest.raises(UserError, match="missing cam_top"):
        open_data(dataset, cameras=("cam_high", "cam_top"))
    with pytest.raises(UserError, match="the policy wants 14 / 6"):
        DemoData([dataset], tuple(CAMERAS), SIZE, 6, 14, 6, True)


def test_random_shift_moves_rgb_and_depth_together(dataset):
    from stack.train.augment import random_shift

    b = open_data(dataset).batch(np.array([4, 5]))
    s = random_shift(b, 3, np.random.default_rng(0))
    assert s["images"]["cam_high"].dtype == torch.uint8
    assert not torch.equal(s["images"]["cam_high"], b["images"]["cam_high"])
    for c in CAMERAS:  # the bright square and the near depth patch stay registered
        bright = s["images"][c][..., 0] > 200
        torch.testing.assert_close(bright, (s["depth"][c] - 0.6).abs() < 1e-3)
    assert random_shift(b, 0, np.random.default_rng(0)) is b
    again = random_shift(b, 3, np.random.default_rng(0))
    assert torch.equal(again["depth"]["cam_left_wrist"], s["depth"]["cam_left_wrist"])


def test_state_noise_touches_only_the_state_and_is_seeded(dataset):
    from stack.train.augment import state_noise

    data = open_data(dataset)
    b = data.batch(np.arange(len(data)))
    s = state_noise(b, 0.05, np.random.default_rng(0))
    d = s["state"] - b["state"]
    assert 0.04 < float(d.std()) < 0.06 and abs(float(d.mean())) < 0.01
    assert s["actions"] is b["actions"] and s["images"] is b["images"]  # targets stay clean
    assert torch.equal(state_noise(b, 0.05, np.random.default_rng(0))["state"], s["state"])
    assert state_noise(b, 0.0, np.random.default_rng(0)) is b


def test_sensor_holes_punch_the_cameras_holes_into_chosen_samples_only(dataset):
    from stack.train.augment import sensor_holes

    data = open_data(dataset)
    b = data.batch(np.arange(len(data)))
    for c in b["depth"]:  # a hole-free pseudo frame with a near patch: the camera can't see it
        b["depth"][c] = torch.full_like(b["depth"][c], 0.5)
        b["depth"][c][:, :4, :4] = 0.03
    s = sensor_holes(b, 0.5, np.random.default_rng(0), sensor_px=2 * SIZE)
    hit = (s["depth"]["cam_high"] == 0).any(dim=(1, 2))
    assert 0 < int(hit.sum()) < len(hit)
    for c in s["depth"]:
        holed = (s["depth"][c] == 0).any(dim=(1, 2))
        assert (s["depth"][c][holed, :4, :4] == 0).all()  # closer than the near limit: no reading
        assert torch.equal(s["depth"][c][~holed], b["depth"][c][~holed])  # the rest untouched
        kept = s["depth"][c] > 0
        assert torch.equal(s["depth"][c][kept], b["depth"][c][kept])  # values never change
    assert s["images"] is b["images"] and s["state"] is b["state"]
    again = sensor_holes(b, 0.5, np.random.default_rng(0), sensor_px=2 * SIZE)
    assert all(torch.equal(again["depth"][c], s["depth"][c]) for c in s["depth"])
    assert sensor_holes(b, 0.0, np.random.default_rng(0)) is b
    for c in b["depth"]:  # nothing but near readings: a holed sample has no depth left
        b["depth"][c] = torch.full_like(b["depth"][c], 0.03)
    blind = sensor_holes(b, 1.0, np.random.default_rng(0), sensor_px=2 * SIZE)
    assert not bool(blind["depth_valid"].any()) and bool(b["depth_valid"].all())
