"""Safety events: every decision the monitors and the supervisor take, with its time.

`Event` is the one event class of the project: the executor, the policy channel and the
recorder use it too. Kinds keep DESIGN.md section 10's names.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

# Depth routing
Z_MOD_OFF = "z_mod_off"  # depth judged unusable: the policy runs without it
Z_MOD_ON = "z_mod_on"  # depth healthy again for the hysteresis window
# A stream judged failed (one event when it fails, one when it is ok again)
RGB_STALE = "rgb_stale"
RGB_FROZEN = "rgb_frozen"
RGB_DROPOUT = "rgb_dropout"
RGB_INVALID = "rgb_invalid"  # blank or malformed image
DEPTH_INVALID = "depth_invalid"  # any depth failure; the detail says which
JOINTS_IMPLAUSIBLE = "joints_implausible"
LINK_LOST = "link_lost"
SENSOR_OK = "sensor_ok"  # a failed stream is healthy again
# Reactions
WATCHDOG = "watchdog"  # the chunk ran out with no new one in sight
POLICY_UNAVAILABLE = "policy_unavailable"  # a request failed (server gone, deadline): once
POLICY_NAN = "policy_nan"  # a chunk with NaN/Inf was rejected
SAFE_HOLD = "safe_hold"
RESUME = "resume"
ABORT = "abort"
ESTOP = "estop"
ESTOP_CLEARED = "estop_cleared"
# Command guards (raised by safety/guard.py and the executor)
GUARD_NAN = "guard_nan"
GUARD_CLAMP = "guard_clamp"
COLLISION_MARGIN = "collision_margin"

RGB_KINDS = {"stale": RGB_STALE, "frozen": RGB_FROZEN, "dropout": RGB_DROPOUT}


def stream_failed_kind(stream: str, cause: str) -> str:
    """The event kind for stream `stream` ("cam/rgb", "cam/depth", "joints", "link") failing."""
    if stream.endswith("/rgb"):
        return RGB_KINDS.get(cause, RGB_INVALID)
    if stream.endswith("/depth"):
        return DEPTH_INVALID
    return JOINTS_IMPLAUSIBLE if stream == "joints" else LINK_LOST


@dataclass(frozen=True)
class Event:
    t: float  # robot clock (s)
    kind: str
    detail: str = ""

    def as_dict(self) -> dict:
        return asdict(self)
