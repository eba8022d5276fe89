"""Running figures of what the executor sent: smoothness and seams, for summaries and benches.

Cheap enough for every control step (a few array operations); `summary()` gives
plain numbers for summary.json.
"""

from __future__ import annotations

import numpy as np

from stack.executor.robot import ARM


class ExecutorStats:
    def __init__(self, control_dt: float) -> None:
        self.dt = control_dt
        self.reset(None)

    def reset(self, q: np.ndarray | None) -> None:
        self.steps = 0
        self._hist: list[np.ndarray] = [] if q is None else [np.asarray(q, float)[ARM]] * 3
        self._prev_policy: np.ndarray | None = None
        self.jerk_sq = 0.0
        self.jerk_n = 0
        self.max_speed = 0.0  # rad/s, any arm joint, any step
        self.seams = 0
        self.max_seam_speed = 0.0  # rad/s of the command at the step a new chunk takes over
        self.max_seam_policy_jump = 0.0  # rad: the blended target's jump there (before limits)
        self.cold_start_jump = 0.0  # rad: the first chunk's jump from the held measured pose
        self.guard_events = 0

    def update(self, q_policy: np.ndarray, q_command: np.ndarray, seam: bool, guarded: bool):
        q = q_command[ARM]
        h = self._hist
        if len(h) == 3:
            j = (q - 3 * h[2] + 3 * h[1] - h[0]) / self.dt**3
            self.jerk_sq += float(j @ j) / len(q)
            self.jerk_n += 1
        speed = float(np.abs(q - h[-1]).max()) / self.dt if h else 0.0
        self.max_speed = max(self.max_speed, speed)
        if seam:  # the first seam is the cold start (hold -> first chunk): kept apart
            self.seams += 1
            jump = (
                float(np.abs(q_policy[ARM] - self._prev_policy).max())
                if self._prev_policy is not None
                else 0.0
            )
            if self.seams == 1:
                self.cold_start_jump = jump
            else:
                self.max_seam_speed = max(self.max_seam_speed, speed)
                self.max_seam_policy_jump = max(self.max_seam_policy_jump, jump)
        self._prev_policy = q_policy[ARM].copy()
        self._hist = [*h[-2:], q.copy()] if h else [q.copy()] * 3
        self.guard_events += int(guarded)
        self.steps += 1

    @property
    def rms_jerk(self) -> float:
        """RMS over steps and arm joints of the command's jerk (rad/s^3)."""
        return float(np.sqrt(self.jerk_sq / self.jerk_n)) if self.jerk_n else 0.0

    def summary(self) -> dict:
        return {
            "steps": self.steps,
            "rms_jerk": round(self.rms_jerk, 3),
            "max_speed": round(self.max_speed, 4),
            "seams": self.seams,
            "max_seam_speed": round(self.max_seam_speed, 4),
            "max_seam_policy_jump": round(self.max_seam_policy_jump, 4),
            "cold_start_jump": round(self.cold_start_jump, 4),
            "guard_events": self.guard_events,
        }
