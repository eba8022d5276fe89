"""The Python face: infer's contract, bad input, checkpoints, configs, conversion."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

import policy
from policy.errors import PolicyError
from robots.aloha.description import load_description
from tests.policy.conftest import make_batch, make_obs, small_config, small_model


def test_infer_contract():
    p = policy.Policy(small_model())
    out = p.infer(make_obs(p.config), z_mod=1, seed=0)
    a = out["actions"]
    assert a.dtype == np.float32 and a.shape == (p.horizon, 14) and np.isfinite(a).all()
    assert np.all((a[:, [6, 13]] >= 0) & (a[:, [6, 13]] <= 1))  # grippers in [0, 1]
    assert [r["layer"] for r in out["routing"]] == list(p.config.core_layers)
    for r in out["routing"]:
        assert r["selected"].shape == r["experts"].shape == (p.config.k_selected,)
        assert np.all(np.diff(r["selected"]) > 0) and r["selected"].max() < p.num_action_tokens
        assert r["n_general"] == 4 and r["n_modality"] == 2
    assert set(out["timing"]) == {"encode_ms", "denoise_ms"}
    assert p.supports_guidance and p.uses_depth and p.capacity_ratio == 0.5
    assert p.cameras == ("cam_high", "cam_left_wrist", "cam_right_wrist")


def test_random_init_chunks_are_near_home():
    """An untrained policy's chunks sit around the robot's home pose: its normalization
    prior is the description's home (arms) and the grippers' mid-range."""
    p = policy.load("core_tiny", seed=0)
    home = load_description().home
    mean, std = p.model.action_mean.numpy(), p.model.action_std.numpy()
    arms = [i for i in range(14) if i not in (6, 13)]
    np.testing.assert_allclose(mean[arms], home[arms], atol=1e-6)
    np.testing.assert_allclose(mean[[6, 13]], 0.5)
    assert np.all((std > 0.1) & (std < 0.5))  # rad (arms), gripper opening (grippers)
    a = p.infer(make_obs(p.config), seed=0)["actions"]
    assert np.abs((a - mean) / std).max() < 5.0  # noise-scale draws, not a drift away


@pytest.mark.parametrize("bad, msg", [
    (lambda o: o["images"].pop("cam_high"), "no 'cam_high'"),
    (lambda o: o["images"].update(cam_high=np.zeros((16, 16, 3), np.uint8)), "expected uint8"),
    (lambda o: o["images"].update(cam_high=np.zeros((32, 32, 3), np.float32)), "expected uint8"),
    (lambda o: o.update(state=np.full(14, np.nan, np.float32)), "NaN"),
    (lambda o: o.update(state=np.zeros(7, np.float32)), "expected [14]"),
    (lambda o: o.pop("depth"), "no 'depth'"),
    (lambda o: o["depth"].update(cam_high=np.zeros((8, 8), np.float32)), "expected float32"),
])
def test_bad_observation_is_one_clear_error(bad, msg):
    p = policy.Policy(small_model())
    obs = make_obs(p.config)
    bad(obs)
    with pytest.raises(PolicyError, match=None) as e:
        p.infer(obs, z_mod=1)
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_partial_depth_is_no_reading():
    p = policy.Policy(small_model())
    obs = make_obs(p.config)
    del obs["depth"]["cam_left_wrist"]
    a = p.infer(obs, seed=1)["actions"]
    obs["depth"]["cam_left_wrist"] = np.zeros((32, 32), np.float32)
    assert np.array_equal(a, p.infer(obs, seed=1)["actions"])


def test_bad_guide_and_z_mod():
    p = policy.Policy(small_model())
    obs = make_obs(p.config)
    with pytest.raises(PolicyError, match="z_mod"):
        p.infer(obs, z_mod=2)
    with pytest.raises(PolicyError, match="guide"):
        p.infer(obs, guide={"actions": np.zeros((3, 14), np.float32), "weights": np.ones(3)})
    g = {"actions": np.zeros((6, 14), np.float32), "weights": np.full(6, 2.0, np.float32)}
    with pytest.raises(PolicyError, match="weights"):
        p.infer(obs, guide=g)


def test_samples_average_draws_that_share_one_encode():
    """samples = N: the chunk is the mean of N Euler integrations, each the chunk a single
    draw from that noise gives; guided, every draw keeps the frozen prefix exactly."""
    m = small_model(samples=3)
    p = policy.Policy(m)
    obs = make_obs(p.config)
    H, A = p.horizon, 14
    with torch.no_grad():
        prep = m.prepare(p._images(obs), m.norm_state(p._state(obs)), torch.tensor([1]),
                         p._depth(obs), prompts=[obs["prompt"]])
        noise = torch.randn((3, H, A), generator=torch.Generator().manual_seed(5))
        draws = [m.denorm_actions(m.sample(prep, noise[i:i + 1])[0])[0] for i in range(3)]
    arms = [i for i in range(A) if i not in (6, 13)]
    a = p.infer(obs, seed=5)["actions"]
    want = torch.stack(draws).mean(0).numpy()
    np.testing.assert_allclose(a[:, arms], want[:, arms], atol=1e-5)
    assert np.abs(draws[0].numpy() - want).max() > 1e-3  # the draws differ: it is a mean

    prev = p.infer(obs, seed=9)["actions"]
    w = np.zeros(H, np.float32)
    w[:4] = 1.0
    g = p.infer(obs, seed=5, guide={"actions": prev, "weights": w, "max_weight": 5.0})
    np.testing.assert_allclose(g["actions"][:4], prev[:4], atol=1e-6)


def test_checkpoint_round_trip(tmp_path):
    m = small_model(seed=3)
    stats = {"state": {"mean": [0.1] * 14, "std": [0.5] * 14},
             "actions": {"mean": [0.2] * 14, "std": [0.4] * 14}}
    policy.save_checkpoint(m, tmp_path / "ck", stats, {"steps": 10})
    p = policy.load(tmp_path / "ck")
    assert p.meta == {"steps": 10} and p.config == m.cfg
    np.testing.assert_allclose(p.model.action_std.numpy(), 0.4)
    obs = make_obs(m.cfg)
    again = policy.Policy(m).infer(obs, seed=2)["actions"]
    assert np.array_equal(p.infer(obs, seed=2)["actions"], again)
    assert not list(tmp_path.glob("ck/*.tmp"))


def test_incompatible_checkpoints_fail_in_one_line(tmp_path):
    m = small_model()
    d = policy.save_checkpoint(m, tmp_path / "ck")
    info = json.loads((d / "config.json").read_text())
    info["config"]["dit_dim"] = 64
    (d / "config.json").write_text(json.dumps(info))
    with pytest.raises(PolicyError, match="does not match its config"):
        policy.load(d)
    info["format"] = "other/9"
    (d / "config.json").write_text(json.dumps(info))
    with pytest.raises(PolicyError, match="format"):
        policy.load(d)
    (d / "config.json").write_text("{not json")
    with pytest.raises(PolicyError, match="not valid JSON"):
        policy.load(d)
    with pytest.raises(PolicyError, match="no checkpoint"):
        policy.load(tmp_path / "missing" / "dir")
    with pytest.raises(PolicyError, match="unknown policy config"):
        policy.load("no_such_config")


def test_config_validation_names_the_key():
    with pytest.raises(PolicyError, match="unknown key 'capacity'"):
        policy.load_config("core_tiny", {"capacity": 0.5})
    with pytest.raises(PolicyError, match="capacity_ratio"):
        policy.load_config("core_tiny", {"capacity_ratio": 1.5})
    with pytest.raises(PolicyError, match="'dit_dim' must be int"):
        policy.load_config("core_tiny", {"dit_dim": "big"})
    with pytest.raises(PolicyError, match="core_layers"):
        policy.load_config("core_tiny", {"core_layers": [9]})


def test_named_configs_all_load():
    names = policy.available()
    for want in ("core_tiny", "dense_tiny", "core_libero", "core_gr1", "core_aloha"):
        assert want in names
    for n in names:
        assert policy.load_config(n).name == n
    d = policy.load_config("dense_tiny")
    assert d.dense and d.routed_layers == () and not d.uses_depth


def test_dense_to_core_conversion():
    dense = policy.build(small_config(dense=True, n_general=1, n_modality=0, uses_depth=False))
    core = policy.dense_to_core(dense, small_config(n_general=3, n_modality=2), seed=1)
    for i in (0, 2):
        ex, ffn = core.dit.layers[i].conditional.experts, dense.dit.layers[i].conditional.ffn
        for e in range(3):  # general experts are copies of the dense FFN
            assert torch.equal(ex.w1[e], ffn.fc1.weight.T)
            assert torch.equal(ex.w2[e], ffn.fc2.weight.T)
        assert not torch.equal(ex.w1[3], ffn.fc1.weight.T)  # modality experts are new
        assert torch.equal(core.dit.layers[i].conditional.cross.q.weight,
                           dense.dit.layers[i].conditional.cross.q.weight)
    assert torch.equal(core.dit.layers[1].conditional.ffn.fc1.weight,
                       dense.dit.layers[1].conditional.ffn.fc1.weight)
    assert torch.equal(core.backbone.patch.weight, dense.backbone.patch.weight)
    assert core.depth is not None
    loss, _ = core.loss(make_batch(core.cfg, 2), torch.Generator().manual_seed(0))
    assert torch.isfinite(loss)
    with pytest.raises(PolicyError, match="differs"):
        policy.dense_to_core(dense, small_config(dit_dim=64, dit_heads=2))
