"""`stack bench SUBJECT`: run one subject's measurement and print its figures."""

from __future__ import annotations

import argparse
import importlib
import json

SUBJECTS = ("executor", "policy", "twin", "recorder", "transport", "episode", "driver")


def bench_command(args: argparse.Namespace) -> int:
    module = importlib.import_module(f"stack.bench.{args.subject}")
    figures = module.run()
    if args.json:
        print(json.dumps(figures))
    else:
        width = max(map(len, figures), default=0)
        for key, value in figures.items():
            shown = f"{value:.4g}" if isinstance(value, float) else value
            print(f"{key:<{width}}  {shown}")
    return 0
