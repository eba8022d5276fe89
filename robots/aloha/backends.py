"""Pick and build an ALOHA backend from its RobotConfig (what the stack's run loop calls)."""

from __future__ import annotations

from typing import Any

from robots.aloha.config import RobotConfig
from robots.aloha.driver import Driver


def make_backend(
    cfg: RobotConfig,
    task: str = "fold",
    task_params: Any = None,
    seed: int = 0,
    driver: Driver | None = None,
):
    """A not yet connected backend. `task_params`: the twin task's params object, or a
    mapping of its fields (a task config's `twin:` section), or None for the defaults;
    the real backend ignores task and seed (the world is real)."""
    if cfg.backend == "twin":
        from robots.aloha.twin_backend import TwinBackend, task_params_from

        return TwinBackend(cfg, task=task, params=task_params_from(task, task_params), seed=seed)
    from robots.aloha.real_backend import RealBackend

    return RealBackend(cfg, driver=driver)


def preflight(cfg: RobotConfig) -> None:
    """Fail fast, before a run writes anything: for the real robot, hardware configured and
    its driver importable (UserError, one line). The twin needs nothing."""
    if cfg.backend == "real":
        from robots.aloha.real_backend import preflight as real_preflight

        real_preflight(cfg)
