"""What several subcommands share: the `--set` option and the output-folder check."""

from __future__ import annotations

import argparse
from pathlib import Path

from stack.errors import UserError


def add_overrides(p: argparse.ArgumentParser, what: str = "a config key") -> None:
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override {what} by its dotted path (repeatable)",
    )


def check_writable(root: Path) -> None:
    """Fail before any work when the output folder cannot be written."""
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = root / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UserError(
            f"cannot write to output folder {root}: {e.strerror}; pick another --out"
        ) from None
