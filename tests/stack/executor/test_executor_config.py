"""configs/executor.yaml loads strictly; overrides are checked like the file."""

from __future__ import annotations

import pytest

from stack.errors import UserError
from stack.executor import load_executor_config


def test_the_shipped_config_loads_and_overrides_apply():
    cfg = load_executor_config()
    assert cfg.strategy in ("open_loop", "temporal_ensemble", "rtc")
    cfg = load_executor_config(["strategy=open_loop", "latency.seconds=auto", "replan=4"])
    assert (cfg.strategy, cfg.latency.seconds, cfg.replan) == ("open_loop", "auto", 4)


def test_auto_replan_is_half_the_policy_chunk():
    cfg = load_executor_config()
    assert cfg.replan == "auto"
    assert [cfg.replan_steps(rows) for rows in (17, 50, 1)] == [8, 25, 1]
    assert load_executor_config(["replan=25"]).replan_steps(17) == 25  # a number wins
    with pytest.raises(ValueError, match="chunk length"):
        cfg.replan_steps(None)


@pytest.mark.parametrize(
    "override, says",
    [
        ("strategy=fast", "strategy"),
        ("replan=0", "replan"),
        ("replan=soon", "replan"),
        ("latency.seconds=-1", "latency.seconds"),
        ("latency.seconds=soon", "latency"),
        ("limits.collision.pairs=[[left_arm, left_arm]]", "collision pair"),
        ("limits.collision.min_distance=0.5", "min_distance"),
        ("smoothing.jerk_scale=2", "jerk_scale"),
        ("limits.no_such_key=1", "no_such_key"),
    ],
)
def test_bad_values_are_one_clear_error(override, says):
    with pytest.raises(UserError, match=says):
        load_executor_config([override])
