"""configs/safety.yaml loads strictly into SafetyConfig, and nonsense is one clear line."""

import dataclasses

import pytest

from safety.config import SafetyConfig
from stack.config import load
from stack.errors import UserError
from stack.paths import configs_dir

YAML = configs_dir() / "safety.yaml"


def test_the_shipped_yaml_is_the_documented_defaults():
    c = load(SafetyConfig, YAML)
    # The YAML writes 1/30 s to 7 digits.
    rep = dataclasses.replace
    c = rep(c, rgb=rep(c.rgb, period_s=1 / 30), depth=rep(c.depth, period_s=1 / 30))
    assert c == SafetyConfig()


@pytest.mark.parametrize("override,says", [
    ("rgb.failed_periods=1.0", "must be below"),
    ("depth.valid.cam_high=[0.3, 0.4]", "depth.valid.cam_high must be [ok, failed]"),
    ("zmod.on_after_s=0", "must be > 0"),
    ("zmod.require=most", "must be one of all, any"),
    ("supervisor.abort_after_s=-1", "must be > 0"),
    ("motion_joints.cam_high=[0, 14]", "joint indices 0..13"),
    ("rgb.frozen_s=fast", "must be a number"),
])
def test_bad_values_are_one_line(override, says):
    with pytest.raises(UserError) as e:
        load(SafetyConfig, YAML, [override])
    assert says in str(e.value) and "\n" not in str(e.value)
