"""Which cameras the loop will read at a capture, asked before the frame arrives: on the
wall clock the twin draws its cameras on a thread of its own, and draws only those
(twin/sensors.py `plan`), so that the loop's thread never draws and the camera thread
keeps up. The readers: the policy at its next request (the monitors check every frame a
request sends), the monitors at their `check_hz`, a recorder at its image rate. A reader
whose frame is due stays due until it reads one, and the twin delivers a frame drawn for
a reader as the newest for at least one step, so a plan made before the frame exists
meets the reader's read.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

from stack.runtime.channel import PolicyChannel

# The policy's cameras are drawn at the capture of the step before a request is wanted
# (it arrives a step or more later, when the request goes: never before it is wanted,
# never superseded), or at the first capture after, and the request waits for it
# (PolicyChannel.await_drawn).
LOOKAHEAD_STEPS = 1


class FrameReader(Protocol):
    def cameras_due(self, stamp: float, coming: Mapping[str, float]) -> set[str]:
        """The cameras whose frame stamped `stamp` this reader would read, `coming`
        ({cam: stamp}) arriving before it."""
        ...


class FramePlan:
    def __init__(self, channel: PolicyChannel, control_dt: float,
                 policy_cameras: Sequence[str], readers: Sequence[FrameReader]) -> None:
        self.channel, self.dt = channel, control_dt
        self.policy_cameras = set(policy_cameras)
        self.readers = list(readers)

    def __call__(self, stamp: float, coming: Mapping[str, float]) -> set[str]:
        """The cameras to draw at the capture stamped `stamp`; `coming`: {cam: stamp} of
        captures on their way with that camera drawn (read first)."""
        due: set[str] = set()
        if (self.channel.wants_within(round(stamp / self.dt), LOOKAHEAD_STEPS)
                and not self.policy_cameras <= set(coming)):  # else the request reads those
            due |= self.policy_cameras
        for reader in self.readers:
            due |= reader.cameras_due(stamp, coming)
        return due
