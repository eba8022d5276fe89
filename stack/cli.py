"""`stack`: the one console script (DESIGN.md section 5).

It only parses: each subcommand's body is in stack/commands/, imported when it runs, so
`stack --help` is instant and a command pays only for what it uses. Bad input anywhere
below raises `UserError`; this module turns it into one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import math
import os
import signal
import sys
import threading
import tomllib
from collections.abc import Callable, Sequence
from typing import NamedTuple

from stack.commands.common import HelpFormatter, add_overrides, add_scene, example
from stack.errors import BAD_INPUT, UserError
from stack.paths import REPO_ROOT
from stack.runtime import process

EXIT_BAD_INPUT = 2
# Episodes and evaluations count seeds from here, demonstrations from 0: a policy trained
# on default demonstrations is never run on its own training seeds by default.
HELD_OUT_SEED = 10000
DISTRIBUTION = "core-vla-stack"  # pyproject.toml's [project] name


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line naming the fix, and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UserError(f"{message} (see `{self.prog} --help`)")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _perturbation(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number (rad)") from None
    if not 0.0 <= value <= 0.2:
        raise argparse.ArgumentTypeError(f"give a std in rad in [0, 0.2], got {value}")
    return value


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number of seconds") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"give a positive number of seconds, got {value}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed '{text}' is not a whole number") from None
    if not 0 <= value < 2**31:
        raise argparse.ArgumentTypeError(f"seed must be in [0, 2^31), got {value}")
    return value


def _add_episode_args(p: argparse.ArgumentParser, *, robot_default: str | None) -> None:
    p.add_argument(
        "--robot",
        default=robot_default,
        required=robot_default is None,
        metavar="NAME",
        help="robot config name (configs/robots): aloha_twin or aloha_real",
    )
    p.add_argument("--task", required=True, metavar="NAME",
                   help="task name (configs/tasks): fold, fold_clothes, pick_vegetables")
    p.add_argument(
        "--policy",
        default=None,
        metavar="P",
        help="checkpoint path, 'scripted', a policy config name (core_tiny, dense_tiny), "
        "zenoh:ENDPOINT or openpi:ws://HOST:PORT; default: the task's shipped checkpoint",
    )
    p.add_argument("--episodes", type=_positive_int, default=1, metavar="N",
                   help="number of episodes")
    p.add_argument(
        "--seed",
        type=_seed,
        default=HELD_OUT_SEED,
        metavar="S",
        help=f"seed of the first episode (then seed+1, ...; default {HELD_OUT_SEED}: "
        "demonstrations count from 0)",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="inject a fault, e.g. depth:cam_high:drop@2.0 (repeatable; DESIGN.md s.7)",
    )
    add_overrides(p, "a config key (robot., task., executor., safety.)")
    # none by default: today's checkpoint and the behaviour fingerprints see the scene as drawn
    add_scene(p, None)
    p.add_argument(
        "--realtime",
        action="store_true",
        help="pace the loop on the wall clock with the policy on its own worker (always so "
        "on the real robot)",
    )
    p.add_argument(
        "--transport",
        default="default",
        metavar="CFG",
        help="zenoh config (configs/transport/CFG.yaml) for a zenoh: policy and the robot "
        "streams",
    )


def _add_run(p: argparse.ArgumentParser) -> None:
    _add_episode_args(p, robot_default=None)
    p.add_argument("--no-depth", action="store_true", help="run without depth (z_mod = 0)")
    p.add_argument(
        "--publish",
        action="store_true",
        help="publish state, cameras, health and commands on zenoh (aloha/{robot}/...)",
    )
    p.add_argument("--out", default="runs", metavar="DIR", help="output folder (default: runs/)")


def _add_eval(p: argparse.ArgumentParser) -> None:
    _add_episode_args(p, robot_default="aloha_twin")
    p.add_argument("--depth", choices=("on", "off"), default="on", help="depth available or not")
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="episodes in parallel over processes (default: number of cores)",
    )
    p.add_argument("--record", action="store_true", help="also write each episode's recording")
    p.add_argument("--out", default="runs", metavar="DIR",
                   help="output folder for eval.json, eval.md, eval.png, eval.rrd (default: runs/)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="go on with the newest unfinished evaluation of the same settings in --out",
    )
    p.add_argument(
        "--fabrics",
        default=None,
        metavar="SEL",
        help="fold: the same seeds on each fabric of configs/fabrics.yaml, one row each: "
        "all, eval (unseen, reported), val (unseen, to choose on), train, or NAME,NAME "
        "(see `stack fabrics`)",
    )
    p.add_argument("--table", action="store_true",
                   help="also print the per-rollout table (eval.md beside eval.json has it)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _add_results(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spec", required=True, metavar="FILE",
                   help="the table's spec: rows, tasks, seeds, the paper's numbers "
                   "(configs/results/*.yaml)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder of the cells' reports (DIR/<task>/<row>/eval.json)")
    p.add_argument("--markdown", default=None, metavar="PATH.md",
                   help="where the table goes, its plot beside it (default: DIR/results.md)")
    p.add_argument("--resume", action="store_true",
                   help="go on with the results run in --out: the rollouts it lacks")
    p.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="episodes in parallel over processes (default: number of cores)")


def _add_demos(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="aloha_twin", metavar="NAME",
                   help="robot config name (a twin)")
    p.add_argument("--task", required=True, metavar="NAME", help="task name (configs/tasks)")
    p.add_argument("--episodes", type=_positive_int, required=True, metavar="N",
                   help="number of seeds to run")
    p.add_argument("--seed", type=_seed, default=0, metavar="S",
                   help="first seed (then seed+1, ...)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="dataset folder (resumes where it stopped; a seed that failed with "
                   "this same commit and config is not run again: see DIR/failed)")
    p.add_argument(
        "--image-size",
        type=_positive_int,
        default=96,
        metavar="PX",
        help="frames are stored letterboxed to PX x PX pixels (the policy's size)",
    )
    p.add_argument(
        "--depth-noise",
        choices=("clean", "camera", "pseudo"),
        default="pseudo",
        help="depth model to train on (default: pseudo, as in the paper)",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="episodes in parallel over processes (default: the number of cores, "
        f"{os.cpu_count() or 1} here)",
    )
    p.add_argument(
        "--stride",
        type=_positive_int,
        default=2,
        metavar="K",
        help="keep camera frames every K control steps (actions at every step)",
    )
    p.add_argument("--keep-failed", action="store_true", help="also keep failed episodes")
    p.add_argument(
        "--perturb",
        type=_perturbation,
        default=0.0,
        metavar="STD",
        help="DART: push the arms off the expert's path by a smooth random offset of this "
        "std (rad) while recording the expert's clean targets (default 0: off)",
    )
    add_scene(p, "train")
    add_overrides(p)


def _add_train(p: argparse.ArgumentParser) -> None:
    from stack.commands.train import add_arguments

    add_arguments(p)


def _add_data(p: argparse.ArgumentParser) -> None:
    from stack.commands.data import add_arguments

    add_arguments(p)


def _add_drill(p: argparse.ArgumentParser) -> None:
    p.add_argument("names", nargs="*", metavar="NAME", help="drills to run (configs/drills.yaml)")
    p.add_argument("--all", dest="all_", action="store_true", help="run the whole catalog")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", default="runs", metavar="DIR",
                   help="where drill recordings go (default: runs/)")
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="drills in parallel over processes (default: number of cores)",
    )


def _add_serve_policy(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", required=True, metavar="P",
                   help="checkpoint path or policy config name")
    p.add_argument(
        "--protocol",
        choices=("zenoh", "openpi"),
        default="zenoh",
        help="zenoh (default; the stack's clients) or openpi (websocket + msgpack, for "
        "openpi_client.WebsocketClientPolicy)",
    )
    p.add_argument(
        "--listen",
        default=None,
        metavar="ENDPOINT",
        help="zenoh endpoint to listen on (default: configs/transport/default.yaml, loopback); "
        "with --protocol openpi HOST:PORT on loopback (default 127.0.0.1:8000)",
    )
    p.add_argument(
        "--prompt",
        default=None,
        metavar="TEXT",
        help="with --protocol openpi: the prompt for observations that send none (default: "
        "none; such an observation is refused)",
    )
    p.add_argument("--name", default=None, metavar="NAME",
                   help="the name it is served under (policy/NAME/; default: the checkpoint "
                   "folder's or config's name)")
    p.add_argument("--transport", default="default", metavar="CFG",
                   help="zenoh config (configs/transport/CFG.yaml)")
    add_overrides(p, "a transport-config key")


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _add_review(p: argparse.ArgumentParser) -> None:
    p.add_argument("path", nargs="+", help="a recording: an episode.rrd, eval.rrd or "
                   "train.rrd; with --routing, run or episode folders (one or more)")
    p.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1")
    p.add_argument("--port", type=_positive_int, default=9090, metavar="PORT",
                   help="TCP port of the web viewer on 127.0.0.1 (with --web)")
    p.add_argument("--routing", action="store_true",
                   help="draw the expert usage of the recorded episodes (per task, subgoal "
                   "and z_mod) to a PNG instead of opening the viewer (docs/routing.md)")
    p.add_argument("--out", default="routing.png", metavar="PNG",
                   help="with --routing: where the figure goes (default routing.png)")
    p.add_argument("--json", action="store_true",
                   help="with --routing: print the usage as one JSON object")


def _add_emulate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", required=True, help="task of the twin behind the followers")
    p.add_argument("--write-config", required=True, metavar="PATH.yaml",
                   help="write a robot config here for `stack run --robot PATH.yaml`")
    p.add_argument("--physics", choices=("twin", "servo"), default="twin",
                   help="the MuJoCo twin (default) or the servos' own response (fast)")
    # the world behind the followers is drawn by this seed (a robot's run cannot choose it):
    # by default the one `stack run` starts at, so that both show the same episode
    p.add_argument("--seed", type=_seed, default=HELD_OUT_SEED,
                   help=f"the twin's and the faults' seed (default {HELD_OUT_SEED}: the "
                   "seed `stack run` starts at)")
    p.add_argument("--dir", default=None, help="where the buses' pty names go (default: a "
                   "new temporary folder)")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="a wire fault, timed from the stack's first command: "
                   "bus:ARM:drop=P@a-b, bus:ARM:corrupt=P@a-b, bus:ARM:unplug@a-b, "
                   "servo:ARM:ID:silent@a-b, servo:ARM:ID:overload@a (repeatable)")
    p.add_argument("--camera-hz", type=float, default=30.0, metavar="HZ",
                   help="frames per second the twin renders for the cameras, as ALOHA's "
                   "run (default 30; 0: none)")
    p.add_argument("--no-depth", action="store_true",
                   help="colour cameras only (default: each camera also a 16-bit depth "
                   "camera, as a RealSense D405)")
    p.add_argument("--camera-size", type=_positive_int, default=None, metavar="PX",
                   help="the rendered frames' side in pixels (default: the twin's camera "
                   "size, so that the policy gets the pixels `stack run --robot aloha_twin` "
                   "gives it)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds (default: serve until stopped)")


def _add_calibrate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", required=True, help="robot config (a Dynamixel ALOHA) or YAML path")
    p.add_argument("--grippers", action="store_true",
                   help="measure the gripper ends instead: torque off, move every gripper by "
                   "hand from fully closed to fully open while the sweep runs (homing "
                   "offsets in the file are kept)")
    p.add_argument("--seconds", type=float, default=8.0, metavar="S",
                   help="how long the gripper sweep listens")
    add_overrides(p, "a robot-config key")


def _add_teleop(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", required=True, help="a real robot with leader arms (or emulate's)")
    p.add_argument("--task", required=True, help="task name (configs/tasks): its prompt")
    p.add_argument("--out", required=True, help="dataset folder (grows with each run)")
    p.add_argument("--episodes", type=_positive_int, default=1, help="episodes to record")
    p.add_argument("--seconds", type=float, default=None, help="length of each episode "
                   "(default: the task's episode_s)")
    p.add_argument("--seed", type=_seed, default=0, help="the first episode's number")
    p.add_argument("--image-size", type=_positive_int, default=96,
                   help="frames are stored letterboxed to this size")
    p.add_argument("--stride", type=_positive_int, default=2,
                   help="keep camera frames every N control steps")
    p.add_argument("--start", choices=("key", "gripper", "now"), default=None,
                   help="what starts each episode: a key (space/Enter; a foot pedal that "
                   "types one), both leader grippers squeezed shut, or nothing (at once); "
                   "default: key in a terminal, else now. Keys also end an episode: "
                   "space/Enter keeps it, r throws it away, q keeps it and stops")
    add_overrides(p, "a config key (robot., task., executor., safety.)")
    # none by default: today's checkpoint and the behaviour fingerprints see the scene as drawn
    add_scene(p, None)


def _add_fabrics(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sheet", default=None, metavar="PATH.png",
                   help="also draw one head-camera frame of each fabric into this PNG")
    p.add_argument("--seed", type=_seed, default=0, metavar="S",
                   help="the episode seed the frames show the cloths laid out by (default 0)")
    _add_json(p)


def _add_bench(p: argparse.ArgumentParser) -> None:
    from stack.commands.bench import SUBJECTS

    p.add_argument("subject", choices=SUBJECTS, help="what to measure")
    _add_json(p)
    depth = p.add_argument_group("stack bench depth")
    depth.add_argument("--frames", type=_positive_int, default=None, metavar="N",
                       help="frames per task's episode (default 8)")
    depth.add_argument("--seconds", type=_positive_seconds, default=None, metavar="S",
                       help="cut each episode at S simulated seconds (default: the task's)")
    depth.add_argument("--out", default=None, metavar="PATH.png",
                       help="also draw one frame per camera: RGB, truth, pseudo, camera")


class Command(NamedTuple):
    name: str
    help: str  # one line: the command list's entry and the top of `stack NAME --help`
    add_arguments: Callable[[argparse.ArgumentParser], None]
    body: str  # module:function, imported when it runs: `stack --help` stays instant
    example: str  # a command line that parses (tests/stack/commands/test_cli_help.py)


COMMANDS: tuple[Command, ...] = (
    Command("run", "run closed-loop episodes and record them", _add_run,
            "stack.commands.run:run_command",
            "stack run --robot aloha_twin --task fold --episodes 2 --out runs"),
    Command("eval", "evaluate a policy over many seeded episodes", _add_eval,
            "stack.commands.evaluate:eval_command",
            "stack eval --task pick_vegetables --policy scripted --episodes 6 --workers 2"),
    Command("results", "the results table: every row of a spec on the same seeds, paired",
            _add_results, "stack.commands.results:results_command",
            "stack results --spec configs/results/paper_table.yaml --out runs/results "
            "--markdown docs/results.md"),
    Command("demos", "scripted demonstrations from the twin, as a dataset", _add_demos,
            "stack.commands.demos:demos_command",
            "stack demos --task fold --episodes 200 --seed 0 --out data/fold"),
    Command("train", "train CoRE-VLA (or the dense ablation) on demonstrations", _add_train,
            "stack.commands.train:train_command",
            "stack train --data data/fold --config core_tiny --out runs/train/core "
            "--set val_episodes=8"),
    Command("data", "datasets in and out: LeRobot v3.0 export and import", _add_data,
            "stack.commands.data:data_command",
            "stack data export --format lerobot data/fold data/fold_lerobot"),
    Command("fabrics", "the fold task's fabric catalog; --sheet draws it", _add_fabrics,
            "stack.commands.fabrics:fabrics_command", "stack fabrics --sheet docs/fabrics.png"),
    Command("drill", "run the sensor-fault drills: a pass/fail report", _add_drill,
            "stack.commands.drill:drill_command", "stack drill --all --workers 2"),
    Command("serve-policy", "serve a policy to robots over zenoh (or openpi's protocol)",
            _add_serve_policy, "stack.commands.serve_policy:serve_policy_command",
            "stack serve-policy --policy policy/weights/fold_core_tiny --protocol openpi"),
    Command("check-robot", "compare the robot's URDF with the twin's MJCF", _add_json,
            "stack.commands.check_robot:check_robot_command", "stack check-robot --json"),
    Command("review", "open a recording in the Rerun viewer; --routing: draw expert usage",
            _add_review, "stack.commands.review:review_command",
            "stack review runs/train/core/train.rrd --web"),
    Command("bench", "measured performance figures", _add_bench,
            "stack.commands.bench:bench_command", "stack bench transport --json"),
    Command("calibrate", "homing offsets of a Dynamixel ALOHA resting in its home pose",
            _add_calibrate, "stack.commands.calibrate:calibrate_command",
            "stack calibrate --robot aloha_real"),
    Command("teleop", "the leader arms drive the followers; episodes recorded as a dataset",
            _add_teleop, "stack.commands.teleop:teleop_command",
            "stack teleop --robot emu.yaml --task fold --out data/teleop --episodes 3"),
    Command("emulate", "an emulated ALOHA on pseudo-terminals, for stack run --robot",
            _add_emulate, "stack.commands.emulate:emulate_command",
            "stack emulate --task fold --write-config emu.yaml"),
)


def version() -> str:
    """The installed package's version; from a source tree that was never installed,
    pyproject.toml's."""
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        pass
    try:
        with (REPO_ROOT / "pyproject.toml").open("rb") as f:
            return f"{tomllib.load(f)['project']['version']} (source tree, not installed)"
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="stack", description="CoRE-VLA control stack for bimanual ALOHA robots.",
                     formatter_class=HelpFormatter,
                     epilog=example("stack demos --task fold --episodes 2 --out demos/fold",
                                    "stack train --help"))
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for c in COMMANDS:
        p = sub.add_parser(c.name, help=c.help, description=c.help[0].upper() + c.help[1:] + ".",
                           epilog=example(c.example), formatter_class=HelpFormatter)
        c.add_arguments(p)
        p.set_defaults(body=c.body)
    return parser


def _body(target: str) -> Callable[[argparse.Namespace], int]:
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    process.limit_heap_arenas()  # before any thread: a long run's memory stays level
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        last = getattr(args, "seed", 0) + getattr(args, "episodes", 1) - 1
        if last >= 2**31:  # every episode's seed must be a valid seed, not only the first
            parser.error(f"--seed {args.seed} with --episodes {args.episodes} runs seeds past "
                         "2^31 - 1: give a smaller --seed")
        return _body(args.body)(args)
    except BAD_INPUT as e:
        prog = getattr(e, "prog", None) or "stack"
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        # A second Ctrl-C (or the group's SIGINT arriving late, after a worker's own
        # KeyboardInterrupt came back first) must not cut the clean exit short: what was
        # kept is written, and the exit status says "interrupted".
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        print("stack: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
