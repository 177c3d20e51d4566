"""Shared pytest setup: headless MuJoCo rendering through EGL, set before anything imports mujoco."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import functools  # noqa: E402

import pytest  # noqa: E402

from dmsnn.engine import BACKENDS, available_backends, make_simulator  # noqa: E402


@pytest.fixture(params=sorted(BACKENDS))
def Simulator(request):  # noqa: N802 - named like the class it stands for, as in Nengo's conftest
    """``make_simulator`` on each backend in turn (those not installed are skipped: CI installs them all)."""
    if request.param not in available_backends():
        pytest.skip(f"backend {request.param!r} is not installed")
    return functools.partial(make_simulator, backend=request.param)
