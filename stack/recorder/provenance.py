"""Where an episode came from: the code revision and the versions of the packages it ran on."""

from __future__ import annotations

import subprocess
from importlib import metadata

from stack.paths import REPO_ROOT

PACKAGES = (
    "core-vla-stack",
    "torch",
    "numpy",
    "mujoco",
    "mink",
    "daqp",
    "ruckig",
    "rerun-sdk",
    "eclipse-zenoh",
    "gym-aloha",
    "opencv-python-headless",
    "transformers",
    "safetensors",
)


def code_revision() -> str:
    """`<commit>` or `<commit>+dirty`, or "unknown" outside a git checkout."""
    try:
        head = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{head}+dirty" if dirty else head


def package_versions() -> dict[str, str]:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions
