"""Shared pytest setup: headless MuJoCo rendering through EGL, set before anything imports mujoco."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
