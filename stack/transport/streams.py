"""A running robot's streams on the bus, so other tools can watch it (DESIGN.md section 12).

    aloha/{robot_id}/state               {"t", "qpos": f64[14], "qvel": f64[14]}
    aloha/{robot_id}/cams/{cam}/rgb      {"t", "image": u8[H, W, 3]}
    aloha/{robot_id}/cams/{cam}/depth    {"t", "depth": f32[H, W]}  (metres)
    aloha/{robot_id}/health              {"t", "z_mod", "sensors": {name: {...}}, "link": {...}}
    aloha/{robot_id}/cmd                 {"t", "step", "q": f64[14]}  what the executor sent

Publishing never blocks the control loop: samples are dropped, not queued, when a
watcher is slow. Only the executor publishes `cmd`; in an exposed deployment the
ACL enforces it (configs/transport/secure.example.yaml), and `decode_command` is what
a separate robot driver would use to check a command before obeying it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from robots.aloha.interface import LinkHealth, Observation
from stack.runtime.step import StepRecord, StepSubscriber
from stack.transport import keys
from stack.transport.codec import DecodeError, decode, encode

JOINTS = 14


class RobotStreams:
    """Publishes one robot's streams on an open session."""

    def __init__(self, session: zenoh.Session, robot_id: str, *, publish_commands: bool = True):
        self.robot_id = keys.check_name(robot_id, "robot id")
        self._session = session
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._publish_commands = publish_commands

    def _put(self, key: str, message: dict) -> None:
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._session.declare_publisher(
                key, congestion_control=zenoh.CongestionControl.DROP
            )
            self._publishers[key] = pub
        pub.put(encode({"v": 1, **message}))

    def publish_state(self, obs: Observation) -> None:
        self._put(keys.state(self.robot_id), {
            "t": float(obs.stamp),
            "qpos": np.asarray(obs.qpos, np.float64),
            "qvel": np.asarray(obs.qvel, np.float64),
        })

    def publish_cameras(self, obs: Observation, depth: bool = True) -> None:
        for cam, frame in obs.cams.items():
            if frame.rgb is not None:
                self._put(keys.camera(self.robot_id, cam, "rgb"),
                          {"t": float(frame.rgb_stamp), "image": frame.rgb})
            if depth and frame.depth is not None:
                self._put(keys.camera(self.robot_id, cam, "depth"),
                          {"t": float(frame.depth_stamp), "depth": frame.depth})

    def publish_health(
        self, t: float, z_mod: int, sensors: dict[str, dict[str, Any]],
        link: LinkHealth | None = None,
    ) -> None:
        self._put(keys.health(self.robot_id), {
            "t": float(t),
            "z_mod": int(z_mod),
            "sensors": {name: _plain(info) for name, info in sensors.items()},
            "link": None if link is None else {
                "connected": bool(link.connected),
                "last_reply_age_s": float(link.last_reply_age_s),
                "detail": link.detail,
            },
        })

    def publish_command(self, step: int, t: float, q: np.ndarray) -> None:
        if not self._publish_commands:
            raise PermissionError("these streams do not publish commands: only the executor does")
        self._put(keys.command(self.robot_id), {
            "t": float(t), "step": int(step), "q": np.asarray(q, np.float64),
        })

    def close(self) -> None:
        for pub in self._publishers.values():
            pub.undeclare()
        self._publishers.clear()


class StreamPublisher(StepSubscriber):
    """The run loop's subscriber that puts every step on the bus.

    Camera frames go out every `camera_every` steps: at 50 Hz, three RGB and three
    depth frames every step would be about 50 MB/s for a viewer that rarely needs it.
    """

    def __init__(
        self, streams: RobotStreams, camera_every: int = 5, depth: bool = True,
        session: zenoh.Session | None = None,
    ):
        if camera_every < 1:
            raise ValueError("camera_every must be at least 1")
        self.streams = streams
        self.camera_every = camera_every
        self.depth = depth
        self._session = session  # closed with the publisher when it opened one

    def close(self) -> None:
        self.streams.close()
        if self._session is not None:
            self._session.close()

    def on_step(self, rec: StepRecord) -> None:
        self.streams.publish_state(rec.obs)
        if rec.step % self.camera_every == 0:
            self.streams.publish_cameras(rec.obs, self.depth)
        self.streams.publish_health(rec.t, rec.z_mod, rec.health)
        self.streams.publish_command(rec.step, rec.t, rec.q_command)


def open_stream_publisher(
    robot_id: str, cfg: Any = None, camera_every: int = 5, depth: bool = True
) -> StreamPublisher:
    """A run's publisher on its own session, listening where the config says
    (`streams_listen`, loopback by default) so that tools can connect and watch."""
    from stack.transport.session import load_config, open_session

    cfg = cfg or load_config()
    session = open_session(cfg, listen=list(cfg.streams_listen))
    return StreamPublisher(RobotStreams(session, robot_id), camera_every, depth, session)


# -- watching ---------------------------------------------------------------------------


def decode_state(data: bytes) -> dict[str, Any]:
    m = _message(data, {"v", "t", "qpos", "qvel"})
    for k in ("qpos", "qvel"):
        _joints(m[k], f"state.{k}")
    return m


def decode_command(data: bytes) -> dict[str, Any]:
    """A command as a robot driver must check it: 14 finite float64 values."""
    m = _message(data, {"v", "t", "step", "q"})
    _require(type(m["step"]) is int, "cmd.step: must be an integer")
    _joints(m["q"], "cmd.q")
    _require(bool(np.isfinite(m["q"]).all()), "cmd.q: holds NaN or Inf")
    return m


def decode_camera(data: bytes, kind: str) -> dict[str, Any]:
    field = "image" if kind == "rgb" else "depth"
    m = _message(data, {"v", "t", field})
    a = m[field]
    _require(isinstance(a, np.ndarray), f"{kind}: must be an array")
    if kind == "rgb":
        _require(a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3, "rgb: not u8 H x W x 3")
    else:
        _require(a.dtype == np.float32 and a.ndim == 2, "depth: not f32 H x W")
    return m


def decode_health(data: bytes) -> dict[str, Any]:
    m = _message(data, {"v", "t", "z_mod", "sensors", "link"})
    _require(m["z_mod"] in (0, 1), "health.z_mod: must be 0 or 1")
    _require(isinstance(m["sensors"], dict), "health.sensors: must be a mapping")
    return m


class RobotWatcher:
    """Subscribes to a robot's streams; every message is decoded and checked, bad ones
    are counted and dropped. `latest[stream]` is the newest good message of each stream
    (`state`, `cmd`, `health`, `cams/{cam}/rgb`, ...)."""

    def __init__(
        self, session: zenoh.Session, robot_id: str,
        on_message: Callable[[str, dict[str, Any]], None] | None = None,
    ):
        self.robot_id = keys.check_name(robot_id, "robot id")
        self.prefix = keys.robot(robot_id, "")
        self.latest: dict[str, dict[str, Any]] = {}
        self.received: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()
        self._on_message = on_message
        self._subs = [
            session.declare_subscriber(
                keys.robot(robot_id, s), zenoh.handlers.Callback(self._on_sample, indirect=False)
            )
            for s in ("state", "cmd", "health", "cams/*/rgb", "cams/*/depth")
        ]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        stream = str(sample.key_expr)[len(self.prefix):]
        try:
            data = sample.payload.to_bytes()
            if stream == "state":
                msg = decode_state(data)
            elif stream == "cmd":
                msg = decode_command(data)
            elif stream == "health":
                msg = decode_health(data)
            else:
                msg = decode_camera(data, stream.rsplit("/", 1)[-1])
        except (DecodeError, ValueError, TypeError, OverflowError):  # counted, never raised
            self.rejected[stream] += 1
            return
        self.received[stream] += 1
        self.latest[stream] = msg
        if self._on_message is not None:
            self._on_message(stream, msg)

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()


def _message(data: bytes, fields: set[str]) -> dict[str, Any]:
    m = decode(data)
    _require(isinstance(m, dict) and set(m) == fields, f"expected fields {sorted(fields)}")
    _require(m["v"] == 1, "unknown message version")
    _require(type(m["t"]) in (int, float), "'t' must be a number")
    return m


def _joints(a: Any, what: str) -> None:
    _require(isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (JOINTS,),
             f"{what}: must be {JOINTS} float64 values")


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise DecodeError(message)


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None  # a health score of NaN: "no reading", sent as null
    return x
