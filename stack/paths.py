"""Where the project's data lives: configs/ beside the packages (editable install)."""

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]


def configs_dir() -> Path:
    return Path(os.environ.get("STACK_CONFIGS", REPO_ROOT / "configs"))
