"""Project-wide test setup."""

import os

# Headless rendering: must be set before anything imports mujoco, or rendering aborts later.
os.environ.setdefault("MUJOCO_GL", "egl")
