"""`stack data export --format lerobot DIR OUT` and `stack data import LEROBOT OUT`."""

from __future__ import annotations

import argparse
from pathlib import Path

from stack.commands.common import HelpFormatter, example

FORMATS = ("lerobot",)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from stack.data.lerobot.video import CODECS

    sub = p.add_subparsers(dest="action", metavar="ACTION", parser_class=type(p))
    sub.required = True
    about = "a `stack demos` dataset as a LeRobot v3.0 dataset"
    ex = sub.add_parser("export", help=about, description=f"Write {about}.",
                        formatter_class=HelpFormatter,
                        epilog=example("stack data export --format lerobot data/fold "
                                       "data/fold_lerobot --codec h264"))
    ex.add_argument("--format", choices=FORMATS, default="lerobot", help="dataset format")
    ex.add_argument("src", metavar="DIR", help="a `stack demos` dataset")
    ex.add_argument("out", metavar="OUT", help="the new dataset's folder (must not exist)")
    ex.add_argument(
        "--codec",
        choices=tuple(CODECS),
        default="lossless",
        help="camera video: lossless (H.264 RGB, every pixel kept; default), h264 (4:2:0, "
        "plays in browsers) or av1 (LeRobot's default); the last two are lossy",
    )
    about = "a LeRobot v3.0 dataset as a `stack demos` dataset"
    im = sub.add_parser("import", help=about, description=f"Read {about}.",
                        formatter_class=HelpFormatter,
                        epilog=example("stack data import data/fold_lerobot data/fold_back "
                                       "--image-size 96"))
    im.add_argument("--format", choices=FORMATS, default="lerobot", help="dataset format")
    im.add_argument("src", metavar="DIR", help="a LeRobot v3.0 dataset's root folder")
    im.add_argument("out", metavar="OUT", help="the demos dataset's folder (must not exist)")
    im.add_argument(
        "--image-size",
        type=int,
        default=None,
        metavar="PX",
        help="letterbox frames to PX x PX pixels (default: as stored, which must be square)",
    )


def data_command(args: argparse.Namespace) -> int:
    if args.action == "export":
        from stack.data.lerobot.export import export_lerobot

        r = export_lerobot(Path(args.src), Path(args.out), args.codec)
        print(f"{r.out}: LeRobot v3.0, {r.episodes} episodes, {r.frames} frames at {r.fps} fps "
              f"in {r.data_files} data file(s), {r.codec} video")
    else:
        from stack.data.lerobot.importer import import_lerobot

        r = import_lerobot(Path(args.src), Path(args.out), args.image_size)
        print(f"{r.out}: {r.episodes} episodes, {r.frames} frames at {r.image_size} px "
              "(a `stack demos` dataset)")
    return 0
