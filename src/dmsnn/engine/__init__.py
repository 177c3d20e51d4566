"""Simulation engine: runs a network description on a backend. :func:`make_simulator` is the one place that builds
a simulator.

Backends: ``"numba"`` (the default, :mod:`~dmsnn.engine.numba_backend`) and ``"brian2"``
(:mod:`~dmsnn.engine.brian2_backend`, the reference: ``pip install -e ".[reference]"``).
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import import_module
from importlib.util import find_spec
from typing import Any

from ..errors import DmsnnError
from ..model.weights import Weights
from .base import Raster, Simulator, SpikeMonitor, State

# backend name -> (module, class, the package it needs)
BACKENDS: dict[str, tuple[str, str, str]] = {
    "numba": ("dmsnn.engine.numba_backend", "NumbaSimulator", "numba"),
    "brian2": ("dmsnn.engine.brian2_backend", "Brian2Simulator", "brian2"),
}


class BackendUnavailable(DmsnnError):
    """A backend whose simulator package is not installed."""


def available_backends() -> list[str]:
    """The backends whose package is installed here."""
    return [name for name, (_, _, package) in BACKENDS.items() if find_spec(package) is not None]


def backend_class(backend: str) -> type[Simulator]:
    """The :class:`Simulator` subclass of ``backend`` (imported on first use: Brian2 is optional and slow to load)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {sorted(BACKENDS)}, got {backend!r}")
    module, name, package = BACKENDS[backend]
    if find_spec(package) is None:
        raise BackendUnavailable(f'backend {backend!r} needs {package}: pip install -e ".[reference]"')
    return getattr(import_module(module), name)


def make_simulator(
    spec, weights: Weights | None = None, *, monitor: SpikeMonitor | None = None, backend: str = "numba", **options: Any
) -> Simulator:
    """A simulator of ``spec`` (a :class:`~dmsnn.model.NetworkSpec`) on ``backend`` (one of :data:`BACKENDS`).

    ``options`` go to the backend (e.g. ``target="cython"`` for Brian2).
    """
    return backend_class(backend)(spec, weights, monitor, **options)


def simulator_for(
    engine: Mapping[str, Any], spec, weights: Weights | None = None, monitor: SpikeMonitor | None = None
) -> Simulator:
    """The simulator a config's ``[engine]`` table asks for: ``backend`` and that backend's own table of options."""
    return make_simulator(
        spec, weights, monitor=monitor, backend=engine["backend"], **engine.get(engine["backend"], {})
    )


__all__ = [
    "BACKENDS",
    "BackendUnavailable",
    "Raster",
    "Simulator",
    "SpikeMonitor",
    "State",
    "Weights",
    "available_backends",
    "backend_class",
    "make_simulator",
    "simulator_for",
]
