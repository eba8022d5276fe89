"""Shared fixtures: the robot description and the arms + table model the twin exposes."""

from __future__ import annotations

import pytest

from robots.aloha.description import load_description
from stack.executor.config import ExecutorConfig
from twin.scene import arms_model as twin_arms_model


@pytest.fixture(scope="session")
def desc():
    return load_description()


@pytest.fixture(scope="session")
def arms_model():
    return twin_arms_model()


@pytest.fixture
def cfg():
    return ExecutorConfig()
