"""Shared pytest setup: headless MuJoCo rendering through EGL, set before anything imports mujoco."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import functools  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from dmsnn.engine import BACKENDS, available_backends, make_simulator  # noqa: E402
from dmsnn.settings_tree import load_settings


@pytest.fixture(params=sorted(BACKENDS))
def Simulator(request):  # noqa: N802 - named like the class it stands for, as in Nengo's conftest
    """``make_simulator`` on each backend in turn (those not installed are skipped: CI installs them all)."""
    if request.param not in available_backends():
        pytest.skip(f"backend {request.param!r} is not installed")
    return functools.partial(make_simulator, backend=request.param)


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small trained planar2dof model on disk (30 iterations), for tests that damage or misuse model files."""
    from dmsnn.modelio import save_model
    from dmsnn.training import train

    path = tmp_path_factory.mktemp("model") / "m.npz"
    save_model(train(load_settings("planar2dof", ["training.iterations=30"])).model, path)
    return path


def npz_arrays(path: Path) -> dict[str, np.ndarray]:
    """Every array of an npz file, by name (to write a damaged copy)."""
    with np.load(path) as z:
        return {k: z[k] for k in z.files}
