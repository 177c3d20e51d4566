"""Shared pytest setup: headless MuJoCo rendering through EGL, set before anything imports mujoco; the ``brian2``
marker's skip where Brian2 is not installed; the fixtures tests in several folders use.

The markers (pyproject.toml, ``--strict-markers``) say what a test needs or costs, so that a run selects by feature:
``-m "not slow"`` is the quick loop, ``-m "not slow and not render and not brian2 and not hardware"`` CI's run on the
plain ``.[test]`` install. ``brian2`` is added here to the Simulator fixture's Brian2 runs, so that a test written on
the fixture is marked without saying so; the other markers are written on the tests."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import functools  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from types import ModuleType  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from dmsnn.engine import BACKENDS, available_backends, make_simulator  # noqa: E402
from dmsnn.settings_tree import load_settings


def pytest_runtest_setup(item: pytest.Item) -> None:
    """A test marked ``brian2`` is skipped, saying how to install it, where Brian2 is not installed."""
    if item.get_closest_marker("brian2") is not None and "brian2" not in available_backends():
        pytest.skip('needs Brian2, the reference simulator: pip install -e ".[reference]"')


@pytest.fixture(params=[pytest.param(b, marks=[pytest.mark.brian2] if b == "brian2" else []) for b in sorted(BACKENDS)])
def Simulator(request):  # noqa: N802 - named like the class it stands for, as in Nengo's conftest
    """``make_simulator`` on each backend in turn (the Brian2 runs marked ``brian2``: CI installs every backend)."""
    return functools.partial(make_simulator, backend=request.param)


@pytest.fixture
def keep_figures(monkeypatch: pytest.MonkeyPatch) -> Callable[..., list[Figure]]:
    """``keep_figures(module, ...)``: the figures the modules' plot functions draw from then on, kept whole, in the
    order drawn, in the list it returns instead of saved (``save_figure`` clears a figure), so that a test reads
    what each Axes holds."""

    def keep(*modules: ModuleType) -> list[Figure]:
        figures: list[Figure] = []

        def save(fig: Figure, out: Path | str) -> Path:
            figures.append(fig)
            return Path(out)

        for module in modules:
            monkeypatch.setattr(module, "save_figure", save)
        return figures

    return keep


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
