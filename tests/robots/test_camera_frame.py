"""CameraFrame: pixels handed as a callable are made once, on first use."""

import math

import numpy as np
import pytest

from robots.aloha.interface import CameraFrame


def test_pixels_are_made_on_first_access_and_kept():
    calls = []

    def make():
        calls.append(1)
        return np.ones((4, 4, 3), np.uint8)

    f = CameraFrame(make, 1.0)
    assert f.arrived("rgb") and not f.arrived("depth") and calls == []
    assert callable(f.source("rgb"))
    assert f.rgb.shape == (4, 4, 3) and f.rgb.sum() == 48 and calls == [1]
    assert isinstance(f.source("rgb"), np.ndarray)  # kept: the monitors get the array now
    g = f.replace(depth=np.zeros((4, 4), np.float32), depth_stamp=1.0)
    assert g.depth_stamp == 1.0 and g.rgb is f.rgb and math.isnan(f.depth_stamp)


def test_an_unknown_stream_is_refused():
    with pytest.raises(ValueError, match="rgb or depth"):
        CameraFrame(None, math.nan).source("ir")
