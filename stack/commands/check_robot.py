"""`stack check-robot`: the URDF of the real robot against the twin's MJCF."""

from __future__ import annotations

import argparse
import json


def check_robot_command(args: argparse.Namespace) -> int:
    from robots.aloha.check import run_check

    report = run_check()
    if args.json:
        print(json.dumps(report.to_dict()))
    else:
        print(report.format())
    return 0 if report.ok else 1
