"""A short episode's recording, read back: the entity contract, rows per step, the layout."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stack.recorder import Recorder, RecordingConfig, WriterSettings
from stack.recorder import entities as E
from stack.recorder.readback import Recording
from tests.stack.recorder import episode

STEPS = 40
EVERY_FRAME = RecordingConfig(image_hz=None, image_cameras=None)
DROP_AT = 30  # depth lost on every camera from this step


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "episode.rrd"
    recs = list(episode.records(STEPS, depth_drop_at=DROP_AT))
    recorder = Recorder(path, WriterSettings(max_frames=STEPS),  # room for all: none kept light
                        images=EVERY_FRAME)
    recorder.start(episode.meta())
    for rec in recs:
        recorder.on_step(rec)
    recorder.finish({"success": False, "score": 50.0, "steps": STEPS})
    return path, recs, recorder.status, Recording(path)


def test_every_contract_entity_is_recorded(recorded):
    _, _, status, rec = recorded
    assert status["error"] is None and status["written"] == STEPS and status["light"] == 0
    paths = rec.entity_paths()
    expected = {E.joints(s) for s in E.JOINT_STAGES} | {
        E.CHUNK, E.CHUNK_LATENCY, E.ROUTING_EXPERTS, E.ROUTING_TOKENS, E.Z_MOD,
        E.SAFETY_EVENTS, E.CLOTH, E.twin_object("cloth_corner"), E.subgoal("grasp_lift"),
        E.CHUNK_PATHS, E.META_CONFIG, E.META_SUMMARY,
    }
    for cam in episode.CAMERAS:
        expected |= {E.cam_rgb(cam), E.cam_depth(cam), E.health(f"{cam}/rgb"),
                     E.health(f"{cam}/depth")}
    assert expected <= paths, sorted(expected - paths)
    assert E.body("vx300s_left/gripper_link") in paths  # the 3D robot


def test_one_row_per_step_for_every_joint_stage(recorded):
    _, recs, _, rec = recorded
    for stage in E.JOINT_STAGES:
        assert rec.steps(E.joints(stage), "Scalars:scalars") == list(range(STEPS)), stage
    rows = np.array(rec.column(E.joints("command"), "Scalars:scalars"))
    assert rows.shape == (STEPS, 14)
    np.testing.assert_allclose(rows, np.stack([r.q_command for r in recs]), atol=1e-12)
    names = rec.column(E.joints("command"), "SeriesLines:names", index=None)
    assert names[0][:2] == ["left_waist", "left_shoulder"] and len(names[0]) == 14
    # per joint, the four stages side by side (what the layout plots)
    elbow = np.array(rec.column(E.joint("right_elbow"), "Scalars:scalars"))
    want = np.stack([[getattr(r, f"q_{s}")[9] for s in E.JOINT_STAGES] for r in recs])
    np.testing.assert_allclose(elbow, want, atol=1e-12)


def test_depth_is_in_metres_and_cleared_when_lost(recorded):
    _, recs, _, rec = recorded
    cam = episode.CAMERAS[0]
    depth = E.cam_depth(cam)
    assert rec.steps(depth, "DepthImage:buffer") == list(range(DROP_AT))
    assert rec.column(depth, "DepthImage:meter")[0] == [1000.0]  # uint16 millimetres
    buf = np.frombuffer(bytes(rec.column(depth, "DepthImage:buffer")[5][0]), np.uint16)
    want = np.rint(recs[5].obs.cams[cam].depth * 1000).reshape(-1)
    np.testing.assert_array_equal(buf, want)
    t = rec.table(depth)  # a Clear leaves an empty buffer: the viewer shows no stale frame
    buffers = t.column(f"{depth}:DepthImage:buffer").to_pylist()
    rows = dict(zip(t.column(E.STEP).to_pylist(), buffers, strict=True))
    assert rows[DROP_AT] == [] and DROP_AT + 1 not in rows


def test_rgb_is_jpeg_of_the_frame(recorded):
    import cv2

    _, recs, _, rec = recorded
    cam = episode.CAMERAS[1]
    blobs = rec.column(E.cam_rgb(cam), "EncodedImage:blob")
    assert len(blobs) == STEPS
    img = cv2.imdecode(np.frombuffer(bytes(blobs[3][0]), np.uint8), cv2.IMREAD_COLOR)
    rgb = cv2.cvtColor(img, cv2.COLOR_BGR2RGB).astype(float)
    assert np.abs(rgb - recs[3].obs.cams[cam].rgb).mean() < 4.0  # JPEG, colours not swapped


def test_chunks_routing_health_and_events(recorded):
    _, recs, _, rec = recorded
    chunk_steps = [r.step for r in recs if r.chunk is not None]
    assert rec.steps(E.CHUNK, "Tensor:data") == chunk_steps
    assert rec.column(E.CHUNK_LATENCY, "Scalars:scalars")[0] == pytest.approx([35.0])
    use = rec.column(E.ROUTING_EXPERTS, "Tensor:data")[0][0]
    assert use["shape"] == [4, 6]  # layers x experts
    assert sum(use["buffer"]) == 4 * 6  # every selected token went to one expert
    health = rec.column(E.health(f"{episode.CAMERAS[0]}/depth"), "Scalars:scalars")
    assert health[DROP_AT - 1] == [1.0] and health[DROP_AT] == [0.0]
    states = rec.column(E.health(f"{episode.CAMERAS[0]}/depth"), "StateChange:state")
    assert states == [["ok"], ["failed"]]
    events = [e[0] for e in rec.column(E.SAFETY_EVENTS, "TextLog:text")]
    assert events[0].startswith("episode start: fold with core_tiny, seed 0")
    assert events[1] == "z_mod_off: depth cam_high: no frame"
    assert events[2].startswith("episode end:") and len(events) == 3
    assert rec.steps(E.SAFETY_EVENTS, "TextLog:text")[:2] == [0, DROP_AT]


def test_routing_trace_and_its_heatmaps(recorded):
    _, recs, _, rec = recorded
    chunks = [r.chunk for r in recs if r.chunk is not None]
    assert rec.steps(E.TRACE_EXPERTS, "Tensor:data") == [r.step for r in recs if r.chunk]
    got = rec.column(E.TRACE_EXPERTS, "Tensor:data")[1][0]
    assert got["shape"] == [4, *episode.TRACE_SHAPE]
    want = np.stack([x["experts"] for x in chunks[1].routing_trace["layers"]])
    np.testing.assert_array_equal(np.asarray(got["buffer"]).reshape(got["shape"]), want)
    p = rec.column(E.TRACE_SCORES, "Tensor:data")[0][0]
    assert p["shape"] == [4, 2, 3, 24]
    assert [v[0] for v in rec.column(E.TRACE_Z_MOD, "Scalars:scalars")] == [
        float(c.routing_trace["z_mod"]) for c in chunks]
    assert rec.column(E.TRACE_LAYERS, "Tensor:data", index=None)[0][0]["buffer"] == [0, 1, 2, 3]
    # the experts x time heatmaps: one column per chunk, each a distribution
    heat = rec.column(E.OVER_TIME_LAYERS, "Tensor:data", index=None)[0][0]
    assert heat["shape"] == [4, 6, len(chunks)]
    h = np.asarray(heat["buffer"]).reshape(heat["shape"])
    np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=1e-6)
    counts = np.bincount(want[0].reshape(-1), minlength=6)
    np.testing.assert_allclose(h[0, :, 1], counts / counts.sum(), rtol=1e-6)
    total = rec.column(E.OVER_TIME_ALL, "Tensor:data", index=None)[0][0]
    assert total["shape"] == [6, len(chunks)]


def test_layout_and_metadata_are_in_the_file(recorded):
    path, _, _, rec = recorded
    assert len(rec.blueprints) == 1
    doc = rec.column(E.META_CONFIG, "TextDocument:text", index=None)[0][0]
    assert '"seed": 0' in doc and '"code_revision"' in doc and '"rerun-sdk"' in doc
    out = subprocess.run([str(Path(sys.executable).with_name("rerun")), "rrd", "verify",
                          str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-500:]


def test_a_camera_slower_than_the_loop_is_logged_once_per_capture(tmp_path):
    # 30 Hz cameras on the 50 Hz loop: between captures the robot re-reads the same frame
    # with its old stamp; the recording holds each capture once, at the step it arrived.
    recs, arrived, cams, tick = [], [], None, None
    for r in episode.records(20):
        if int(r.t * 30.0 + 1e-9) != tick:  # a new capture, stamped at its clock tick
            tick = int(r.t * 30.0 + 1e-9)
            cams = {c: f.replace(rgb_stamp=tick / 30.0, depth_stamp=tick / 30.0)
                    for c, f in r.obs.cams.items()}
            arrived.append(r.step)
        recs.append(dataclasses.replace(r, obs=dataclasses.replace(r.obs, cams=cams)))
    path = tmp_path / "episode.rrd"
    recorder = Recorder(path, WriterSettings(max_frames=len(recs)), images=EVERY_FRAME)
    recorder.start(episode.meta())
    for r in recs:
        recorder.on_step(r)
    recorder.finish({})
    back = Recording(path)
    assert len(arrived) == 12  # 20 steps of 20 ms = 0.4 s: ticks 0..11 of a 30 Hz clock
    for cam in episode.CAMERAS:
        assert back.steps(E.cam_rgb(cam), "EncodedImage:blob") == arrived
        assert back.steps(E.cam_depth(cam), "DepthImage:buffer") == arrived


def test_by_default_the_head_camera_is_kept_at_5_hz_and_the_wrists_as_the_policy_saw_them(
        tmp_path):
    # 30 Hz captures on the 50 Hz loop for 1.2 s: 36 captures, every 6th kept (5 Hz).
    recs, tick = [], None
    for r in episode.records(60):
        if int(r.t * 30.0 + 1e-9) != tick:
            tick = int(r.t * 30.0 + 1e-9)
            cams = {c: f.replace(rgb_stamp=tick / 30.0, depth_stamp=tick / 30.0)
                    for c, f in r.obs.cams.items()}
        seen = {"images": {c: np.zeros((8, 8, 3), np.uint8) for c in cams}} if r.chunk else None
        recs.append(dataclasses.replace(r, obs=dataclasses.replace(r.obs, cams=cams),
                                        policy_input=seen))
    path = tmp_path / "episode.rrd"
    recorder = Recorder(path, WriterSettings(max_frames=len(recs)))
    recorder.start(episode.meta())
    for r in recs:
        recorder.on_step(r)
    recorder.finish({})
    back = Recording(path)
    kept = back.steps(E.cam_rgb("cam_high"), "EncodedImage:blob")
    times = [recs[k].obs.cams["cam_high"].rgb_stamp for k in kept]
    assert len(kept) == 6 and np.allclose(np.diff(times), 0.2)
    assert back.steps(E.cam_depth("cam_high"), "DepthImage:buffer") == kept
    paths = back.entity_paths()
    for cam in ("cam_left_wrist", "cam_right_wrist"):
        assert E.cam_rgb(cam) not in paths and E.cam_depth(cam) not in paths
        assert E.policy_input_rgb(cam) in paths  # what the policy saw of it, per chunk


@pytest.mark.parametrize("bad", [{"image_hz": 0}, {"image_hz": float("nan")}])
def test_a_recording_rate_that_makes_no_sense_is_refused(bad):
    with pytest.raises(ValueError, match="image_hz"):
        RecordingConfig(**bad)
