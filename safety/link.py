"""The link to the robot: connected, answering, and delivering new joint readings."""

from __future__ import annotations

from typing import Any

from safety.config import LinkConfig
from safety.health import FUTURE_TOLERANCE_S, OK, HealthState, failed


class LinkMonitor:
    def __init__(self, cfg: LinkConfig) -> None:
        self.cfg = cfg

    def update(self, t: float, reading_stamp: float, link: Any | None = None) -> HealthState:
        """`link`: the backend's LinkHealth (connected, last_reply_age_s, detail), if any."""
        limit = self.cfg.timeout_s
        if link is not None:
            if not link.connected:
                detail = f": {link.detail}" if link.detail else ""
                return failed("lost", f"robot link down{detail}")
            if link.last_reply_age_s > limit:
                return failed("lost", f"no reply from the robot for {link.last_reply_age_s:.3f} s "
                              f"(limit {limit:g} s)")
        age = t - reading_stamp
        if age < -FUTURE_TOLERANCE_S:
            return failed("lost", f"joint reading stamped {-age:.3f} s in the future: the "
                          "robot's clock is broken")
        if age > limit:
            return failed("lost", f"no new joint reading for {age:.3f} s (limit {limit:g} s)")
        return OK
