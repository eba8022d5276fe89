"""Robot streams on the key space: what the robot read and what the executor sent, for
any tool to watch; malformed samples are counted and dropped, never a crash."""

from __future__ import annotations

import time

import numpy as np
import pytest

from robots.aloha.interface import CameraFrame, LinkHealth, Observation
from stack.runtime.step import StepRecord
from stack.transport.codec import DecodeError, encode
from stack.transport.session import load_config, open_session
from stack.transport.streams import (
    RobotStreams,
    RobotWatcher,
    StreamPublisher,
    decode_command,
    open_stream_publisher,
)


def observation(t: float) -> Observation:
    rng = np.random.default_rng(int(t * 100))
    cams = {c: CameraFrame(rng.integers(0, 256, (8, 10, 3), dtype=np.uint8), t,
                           rng.uniform(0.2, 2, (8, 10)).astype(np.float32), t)
            for c in ("cam_high", "cam_left_wrist")}
    return Observation(t, rng.normal(size=14), rng.normal(size=14), cams)


def wait_for(cond, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        time.sleep(0.02)
    return cond()


@pytest.fixture
def bus(endpoint):
    cfg = load_config()
    robot = open_session(cfg, listen=[endpoint])
    tool = open_session(cfg, listen=[], connect=[endpoint])
    yield robot, tool
    tool.close()
    robot.close()


def test_a_watcher_sees_every_stream_of_a_run(bus):
    robot, tool = bus
    watcher = RobotWatcher(tool, "aloha")
    time.sleep(0.3)  # let the subscriptions reach the robot's session
    pub = StreamPublisher(RobotStreams(robot, "aloha"), camera_every=2)
    sent = []
    for step in range(4):
        obs = observation(step * 0.02)
        q = np.linspace(-1, 1, 14) * step
        sent.append((obs, q))
        pub.on_step(StepRecord(step=step, t=obs.stamp, obs=obs, q_measured=obs.qpos,
                               q_policy=q, q_limited=q, q_command=q, z_mod=step % 2,
                               health={"cam_high/rgb": {"state": "ok", "score": float("nan")}}))
    assert wait_for(lambda: watcher.received["cmd"] == 4 and watcher.received["state"] == 4)
    assert wait_for(lambda: watcher.received["cams/cam_high/rgb"] == 2)  # every 2nd step
    assert watcher.received["cams/cam_left_wrist/depth"] == 2
    last_obs, last_q = sent[-1]
    assert np.array_equal(watcher.latest["cmd"]["q"], last_q)
    assert watcher.latest["cmd"]["step"] == 3
    assert np.array_equal(watcher.latest["state"]["qpos"], last_obs.qpos)
    rgb = watcher.latest["cams/cam_high/rgb"]
    assert np.array_equal(rgb["image"], sent[2][0].cams["cam_high"].rgb)
    health = watcher.latest["health"]
    assert health["z_mod"] == 1 and health["sensors"]["cam_high/rgb"]["score"] is None
    assert sum(watcher.rejected.values()) == 0
    watcher.close()


def test_a_run_publishes_where_the_config_says(endpoint):
    import dataclasses

    cfg = dataclasses.replace(load_config(), streams_listen=[endpoint])
    pub = open_stream_publisher("aloha", cfg, camera_every=1)
    try:
        with open_session(cfg, listen=[], connect=[endpoint]) as tool:
            watcher = RobotWatcher(tool, "aloha")
            time.sleep(0.3)
            obs = observation(0.0)
            pub.on_step(StepRecord(step=0, t=0.0, obs=obs, q_measured=obs.qpos,
                                   q_policy=obs.qpos, q_limited=obs.qpos, q_command=obs.qpos,
                                   z_mod=1))
            assert wait_for(lambda: watcher.received["cmd"] == 1)
            watcher.close()
    finally:
        pub.close()


def test_link_health_is_published(bus):
    robot, tool = bus
    watcher = RobotWatcher(tool, "aloha")
    time.sleep(0.3)
    RobotStreams(robot, "aloha").publish_health(
        1.5, 0, {}, LinkHealth(False, 0.8, "USB reset"))
    assert wait_for(lambda: "health" in watcher.latest)
    assert watcher.latest["health"]["link"] == {
        "connected": False, "last_reply_age_s": 0.8, "detail": "USB reset"}


def test_malformed_samples_are_counted_and_dropped(bus):
    robot, tool = bus
    watcher = RobotWatcher(tool, "aloha")
    time.sleep(0.3)
    robot.put("aloha/aloha/cmd", b"not a frame")
    robot.put("aloha/aloha/cmd", encode({"v": 1, "t": 0.0, "step": 1, "q": np.zeros(13)}))
    robot.put("aloha/aloha/state", encode({"v": 1, "t": 0.0, "qpos": np.zeros(14)}))
    robot.put("aloha/aloha/cams/cam_high/rgb", encode({"v": 1, "t": 0.0,
                                                       "image": np.zeros((4, 4), np.uint8)}))
    RobotStreams(robot, "aloha").publish_command(5, 0.1, np.zeros(14))
    assert wait_for(lambda: watcher.received["cmd"] == 1)
    assert wait_for(lambda: sum(watcher.rejected.values()) == 4)
    assert watcher.rejected["cmd"] == 2 and watcher.latest["cmd"]["step"] == 5


def test_a_command_must_be_finite_and_whole():
    good = encode({"v": 1, "t": 0.0, "step": 3, "q": np.zeros(14)})
    assert decode_command(good)["step"] == 3
    for q in (np.full(14, np.nan), np.zeros(14, np.float32), np.zeros((2, 7))):
        with pytest.raises(DecodeError):
            decode_command(encode({"v": 1, "t": 0.0, "step": 3, "q": q}))


def test_streams_that_are_not_the_executor_cannot_command(bus):
    robot, _ = bus
    with pytest.raises(PermissionError, match="only the executor"):
        RobotStreams(robot, "aloha", publish_commands=False).publish_command(0, 0.0, np.zeros(14))
    with pytest.raises(ValueError, match="robot id"):
        RobotStreams(robot, "aloha/*")
