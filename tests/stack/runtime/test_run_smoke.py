"""`stack run` end to end on a short episode: the output contract of DESIGN.md section 5."""

import json

import pytest

from stack.cli import main

SUMMARY_KEYS = {
    "robot",
    "task",
    "policy",
    "seed",
    "success",
    "score",
    "subgoals",
    "measures",
    "steps",
    "sim_time_s",
    "wall_time_s",
    "depth_available_fraction",
    "z_mod_switches",
    "safety_events",
    "limit_violations",
    "recording",
}
FAST = ["--set", "robot.twin.camera.width=64", "--set", "robot.twin.camera.height=64"]


@pytest.mark.parametrize(
    "task, policy, note",
    [
        ("fold", "fold_core_tiny", "default checkpoint"),  # the shipped CoRE-VLA policy
        ("pick_vegetables", "scripted", "no trained checkpoint"),
        ("fold_clothes", "scripted", "no trained checkpoint"),
    ],
)
def test_run_writes_summary_and_recording(task, policy, note, tmp_path, capsys):
    out = tmp_path / "runs"
    argv = [
        "run",
        "--robot",
        "aloha_twin",
        "--task",
        task,
        "--seed",
        "3",
        "--out",
        str(out),
        "--set",
        "task.episode_s=0.5",
        *FAST,
    ]
    assert main(argv) == 0
    (episode,) = list(out.iterdir())
    summary = json.loads((episode / "summary.json").read_text())
    assert set(summary) >= SUMMARY_KEYS
    assert summary["task"] == task and summary["seed"] == 3
    assert summary["steps"] == 25 and summary["limit_violations"] == 0
    assert summary["policy"] == policy and note in summary["policy_note"]
    if task == "fold":  # the rubric's measurements say how far from a fold it ended
        assert summary["measures"]["area_ratio"] > 0.9 and summary["measures"]["held"] == 0.0
    elif task == "fold_clothes":  # the four subgoals, and how far each fold is from done
        assert list(summary["subgoals"]) == ["left_sleeve", "right_sleeve", "first_fold",
                                             "second_fold"]
        assert summary["measures"]["first_fold_tol"] == 0.03 and summary["score"] == 0
    else:  # what the reset drew, and how far each distractor was pushed (never scored)
        kinds = summary["variation"]["distractors"].split(",")
        assert summary["variation"]["layout"] == "wide" and 1 <= len(kinds) <= 2
        assert set(summary["measures"]) == {f"{k}_moved" for k in kinds}
    assert (episode / "episode.rrd").stat().st_size > 0
    if task == "fold":  # what the learned policy saw, logged at each request it was sent
        from stack.recorder import entities as E
        from stack.recorder.readback import Recording

        paths = Recording(episode / "episode.rrd").entity_paths()
        assert all(E.policy_input_rgb(c) in paths
                   for c in ("cam_high", "cam_left_wrist", "cam_right_wrist"))
    table = capsys.readouterr().out
    assert episode.name in table and "success" in table


def test_same_seed_same_commands(tmp_path):
    """Determinism: two runs of one seed send the same commands (sim clock); another
    seed (another scene layout) sends others, so the digest is not a constant."""
    runs = []
    for i, seed in enumerate((5, 5, 6)):
        out = tmp_path / f"r{i}"
        argv = ["run", "--robot", "aloha_twin", "--task", "pick_vegetables", "--seed", str(seed),
                "--out", str(out), "--set", "task.episode_s=0.6", *FAST]
        assert main(argv) == 0
        (episode,) = list(out.iterdir())
        runs.append(json.loads((episode / "summary.json").read_text()))
    keys = ("command_digest", "score", "steps", "safety_events")
    assert [runs[0][k] for k in keys] == [runs[1][k] for k in keys]
    assert runs[2]["command_digest"] != runs[0]["command_digest"]


def test_no_depth_runs_a_twin_without_depth_cameras(tmp_path):
    """--no-depth: z_mod = 0 throughout, and no depth is rendered or recorded (the
    recording's camera views are what the policy could see)."""
    from stack.recorder import entities as E
    from stack.recorder.readback import Recording

    out = tmp_path / "runs"
    argv = ["run", "--robot", "aloha_twin", "--task", "fold", "--seed", "3", "--no-depth",
            "--out", str(out), "--set", "task.episode_s=0.3", "--set",
            "recording.image_cameras=null", *FAST]
    assert main(argv) == 0
    (episode,) = list(out.iterdir())
    summary = json.loads((episode / "summary.json").read_text())
    assert summary["depth_available_fraction"] == 0.0 and summary["z_mod_switches"] == 0
    paths = Recording(episode / "episode.rrd").entity_paths()
    cams = ("cam_high", "cam_left_wrist", "cam_right_wrist")
    assert all(E.cam_rgb(c) in paths for c in cams)
    assert not any(E.cam_depth(c) in paths for c in cams)


def test_a_camera_without_a_frame_at_a_request_is_no_crash():
    """A camera read that gives nothing at the step a chunk is asked for (before the
    monitors could judge it): the request waits a step (it used to raise out of the
    policy), and the episode carries on."""
    from stack.setup import assemble

    class DropsOnce:
        def __init__(self, robot):
            self._robot, self.reads = robot, 0

        def read(self):
            obs = self._robot.read()
            self.reads += 1
            if self.reads == 10:  # step 8, which asks for the second chunk
                frame = obs.cams["cam_high"]
                obs.cams["cam_high"] = frame.replace(rgb=None, depth=None)
            return obs

        def __getattr__(self, name):
            return getattr(self._robot, name)

    ctx = assemble.prepare(robot="aloha_twin", task="fold", policy="core_tiny", faults=[],
                           overrides=["task.episode_s=0.4", *FAST[1::2]], depth=True,
                           realtime=False)
    summary = assemble.run_one(ctx, 3, None, record=False, progress_desc=None,
                               wrap_robot=lambda robot, seed: DropsOnce(robot))
    assert summary["steps"] == 20 and summary["limit_violations"] == 0
    assert not [e for e in summary["safety_events"] if e["kind"] in ("watchdog", "safe_hold")]


def test_the_wall_clock_loop_records_its_lateness(tmp_path):
    """--realtime: summary.json's loop section and /loop/lateness_ms in the recording; on
    simulated time neither lateness nor deadlines exist."""
    from stack.recorder import entities as E
    from stack.recorder.readback import Recording

    for realtime in (True, False):
        out = tmp_path / f"runs_{realtime}"
        argv = ["run", "--robot", "aloha_twin", "--task", "pick_vegetables", "--policy",
                "scripted", "--out", str(out), "--set", "task.episode_s=0.4",
                *(["--realtime"] if realtime else [])]
        assert main(argv) == 0
        (episode,) = list(out.iterdir())
        loop = json.loads((episode / "summary.json").read_text())["loop"]
        paths = Recording(episode / "episode.rrd").entity_paths()
        if realtime:
            assert loop["clock"] == "wall" and loop["steps"] == 20 and loop["period_ms"] == 20
            assert loop["missed_deadlines"] >= 0 and loop["jitter_ms_max"] >= 0
            assert E.LOOP_LATENESS in paths
        else:
            assert loop == {"clock": "sim"} and E.LOOP_LATENESS not in paths


def test_the_wall_clock_draws_the_first_frames_before_its_clock_starts(monkeypatch):
    """A renderer's first frame costs several later ones (the twin's llvmpipe compiles its
    shaders): on the wall clock it is drawn before step 0, which would otherwise pay it as
    a missed deadline; on simulated time nothing is drawn that the loop does not read."""
    from stack.runtime import pacing
    from stack.setup import assemble
    from twin.sensors import CameraSensors

    events = []
    draw, start = CameraSensors.draw, pacing.LoopClock.start

    def drawing(self, *a, **k):
        events.append("draw")
        return draw(self, *a, **k)

    def starting(self):
        events.append("start")
        return start(self)

    monkeypatch.setattr(CameraSensors, "draw", drawing)
    monkeypatch.setattr(pacing.LoopClock, "start", starting)
    for realtime in (True, False):
        events.clear()
        ctx = assemble.prepare(robot="aloha_twin", task="pick_vegetables", policy="scripted",
                               faults=[], overrides=["task.episode_s=0.06", *FAST[1::2]],
                               depth=True, realtime=realtime)
        assemble.run_one(ctx, 3, None, record=False, progress_desc=None)
        before_step_0 = events[: events.index("start")]
        assert ("draw" in before_step_0) == realtime, (realtime, events[:12])
