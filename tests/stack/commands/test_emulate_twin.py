"""The emulated ALOHA with the MuJoCo twin behind its followers, as `stack emulate` builds
it: a goal position written on the wire moves the twin's joint, the twin's joint comes back
as present position, the twin's cameras arrive as frames through VideoCapture, and the
leaders report the scripted expert's motion; each camera is also a 16-bit depth camera."""

import threading

import numpy as np
import pytest

pytest.importorskip("dynamixel_sdk")

from robots.aloha.drivers.dynamixel import DynamixelAloha  # noqa: E402
from stack.setup.emulator import make_emulator  # noqa: E402


def _serve_while(emu, side) -> dict:
    """Run the emulator on this thread (its loop must run where the twin was made) while
    `side(out)`, the stack's side, runs on another; -> `out`, with "error" if it raised."""
    out: dict = {}

    def run_side() -> None:
        try:
            side(out)
        except Exception as e:  # reported by the caller, in the test's thread
            out["error"] = e
        finally:
            emu.request_stop()

    with emu.start(loop=False):
        worker = threading.Thread(target=run_side, daemon=True)
        worker.start()
        emu.run(duration=30.0)
        worker.join(timeout=5.0)
    return out


def test_the_twin_moves_by_goal_positions_and_streams_its_cameras(tmp_path):
    emu, twin = make_emulator("fold", tmp_path / "dev", physics="twin", camera_hz=5.0,
                              camera_size=32)
    def drive(out: dict) -> None:
        args = emu.robot_config()["real"]["driver_args"]
        d = DynamixelAloha(device=emu.port("follower_left"), **args)
        d.open()
        q0 = d.read_joints().positions
        q = q0.copy()
        q[0] += 0.15  # left waist
        for _ in range(40):
            d.read_joints()
            d.write_joints(q)
            threading.Event().wait(0.02)
        out.update(q0=q0, q=d.read_joints().positions, twin_q=twin.joints()[0].copy(),
                   frame=d.read_camera("cam_high"), leaders=d.read_leaders().positions)
        d.close()

    out = _serve_while(emu, drive)
    twin.close()
    assert "error" not in out, out.get("error")
    assert out["q"][0] - out["q0"][0] == pytest.approx(0.15, abs=0.02)  # the twin's waist moved
    assert out["twin_q"][0] == pytest.approx(out["q"][0], abs=0.01)  # read back from the twin
    frame = out["frame"]
    assert frame is not None and frame.rgb.shape == (32, 32, 3)
    # and a depth camera aligned to it: metres, the twin's depth-camera noise, holes NaN
    assert frame.depth.shape == (32, 32) and frame.depth.dtype == np.float32
    seen = frame.depth[np.isfinite(frame.depth)]
    assert seen.size > 0.2 * frame.depth.size and 0.2 < np.median(seen) < 3.0
    assert np.all(np.isfinite(out["leaders"])) and out["leaders"].shape == (14,)


def test_followers_rest_in_the_twins_start_pose_until_driven(tmp_path):
    """Before a stack connects, no servo drives the followers (torque off): they must stay
    in the pose the twin starts its episodes in. Re-aiming the twin's actuators at where
    the arms are each step let gravity pull them down step by step (the elbows and wrists
    0.2-0.4 rad off home after 3 s), and every emulated episode then began from a pose the
    policy never saw."""
    emu, twin = make_emulator("fold", tmp_path / "dev", physics="twin", camera_hz=0.0)
    with emu.start(loop=False):
        emu.run(duration=1.5)  # the world runs on its own, as while a stack loads its policy
        args = emu.robot_config()["real"]["driver_args"]
        d = DynamixelAloha(device=emu.port("follower_left"), **args)
        d.open()
        q = d.read_joints().positions
        d.close()
    home = twin.description.to_native(twin.description.home, "real")
    twin.close()
    assert np.abs(q - home).max() < 0.03, np.round(q - home, 3)


def test_the_emulated_world_is_the_episode_stack_run_starts_at():
    """The world behind the followers is drawn by emulate's --seed (a run over a robot
    cannot choose it): left out on both, emulate and `stack run` show the same episode
    (emulate defaulted to seed 0 while run started at 10000: the two were compared on
    different cloths)."""
    from stack.cli import build_parser

    parse = build_parser().parse_args
    emulate = parse(["emulate", "--task", "fold", "--write-config", "e.yaml"])
    run = parse(["run", "--robot", "e.yaml", "--task", "fold"])
    assert emulate.seed == run.seed


def test_the_cameras_give_the_pixels_a_twin_run_gives_the_policy(tmp_path):
    """By default the emulated cameras are drawn at the twin's camera size and reach the
    policy through the stack's own resize, as in `stack run --robot aloha_twin`: through
    JPEG and the wire, the policy's 96 px view of cam_high is the twin's to about 2.6 grey
    levels (drawn at 96 px and coded at that size, it was 4.6 off)."""
    from stack.runtime.observation import letterbox
    from stack.setup.robots import make_backend
    from stack.setup.run_config import load_run_config

    emu, world = make_emulator("fold", tmp_path / "dev", physics="twin", camera_hz=10.0)
    def look(out: dict) -> None:
        args = emu.robot_config()["real"]["driver_args"]
        args.pop("depth_cameras")  # colour is what this test looks at
        d = DynamixelAloha(device=emu.port("follower_left"), **args)
        d.open()  # waits for the first frame
        out["frame"] = d.read_camera("cam_high").rgb
        d.close()

    out = _serve_while(emu, look)
    world.close()
    assert "error" not in out, out.get("error")
    cfg = load_run_config("aloha_twin", "fold")
    twin = make_backend(cfg.robot, cfg.task, seed=0)
    twin.connect()
    expected = twin.read().cams["cam_high"].rgb
    twin.close()
    got = out["frame"]
    assert got.shape == expected.shape
    diff = np.abs(letterbox(got, 96).astype(float) - letterbox(expected, 96)).mean()
    assert diff < 3.5, diff


def test_the_leaders_replay_the_expert_from_the_stacks_first_command(tmp_path):
    """A teleoperator starts moving when the episode starts. The expert's plan runs on the
    world's clock from its first call; made at the emulator's start, it was over (the arms
    at rest after the fold) by the time a `stack teleop` seconds later recorded anything."""
    emu, twin = make_emulator("fold", tmp_path / "dev", physics="twin", camera_hz=0.0)
    home = twin.description.to_native(twin.description.home, "real")
    def operate(out: dict) -> None:
        args = emu.robot_config()["real"]["driver_args"]
        d = DynamixelAloha(device=emu.port("follower_left"), **args)
        threading.Event().wait(1.5)  # the stack loads its policy meanwhile
        d.open()
        out["waiting"] = d.read_leaders().positions
        q = d.read_joints().positions
        for _ in range(60):  # the episode: the followers are commanded
            d.write_joints(q)
            out["moving"] = d.read_leaders().positions
            threading.Event().wait(0.02)
        d.close()

    out = _serve_while(emu, operate)
    twin.close()
    assert "error" not in out, out.get("error")
    assert np.abs(out["waiting"] - home).max() < 0.01
    assert np.abs(out["moving"] - home).max() > 0.05  # on its way to the cloth
