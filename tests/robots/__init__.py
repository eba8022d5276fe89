import os

# MuJoCo picks its GL backend on first import: headless EGL for every test that renders.
os.environ.setdefault("MUJOCO_GL", "egl")
