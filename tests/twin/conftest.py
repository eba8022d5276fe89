import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

import twin  # noqa: E402


@pytest.fixture(scope="module")
def pick_world():
    """One pick_vegetables world with rendering, shared within a test module."""
    world = twin.make_world("pick_vegetables", seed=0)
    yield world
    world.close()
