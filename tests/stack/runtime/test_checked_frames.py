"""Every frame a policy is given has had its content checked in that step, although the
monitors check the twin's cameras at 10 Hz only (its pixels are made when read)."""

from __future__ import annotations

from stack.runtime.step import StepRecord, StepSubscriber
from stack.setup import assemble


class Requests(StepSubscriber):
    def __init__(self) -> None:
        self.sent: list[tuple[float, dict]] = []

    def on_step(self, rec: StepRecord) -> None:
        if rec.policy_input is not None:
            self.sent.append((rec.t, rec.policy_input))


def test_no_request_carries_a_black_frame_that_no_check_saw():
    # Black from capture 19 (0.633 s), after the 10 Hz check of capture 18 and before a
    # request at 0.64 s (requests every 8 steps, 0.16 s).
    ctx = assemble.prepare(robot="aloha_twin", task="fold", policy="core_tiny",
                           faults=["rgb:cam_high:black@0.62-0.9"],
                           overrides=["task.episode_s=2.2", "robot.twin.camera.width=64",
                                      "robot.twin.camera.height=64"],
                           depth=True, realtime=False)
    seen = Requests()
    summary = assemble.run_one(ctx, 3, None, record=False, progress_desc=None,
                               subscribers=[seen])
    assert summary["steps"] == 110
    times = [t for t, _ in seen.sent]
    assert any(t < 0.62 for t in times) and any(t > 0.9 for t in times)  # asked, held, asked
    for t, pin in seen.sent:
        assert pin["images"]["cam_high"].any(), f"a black cam_high frame went out at t = {t}"
