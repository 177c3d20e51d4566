"""Simulation engine: runs a network description. :func:`make_simulator` is the one place that builds one."""

from .simulator import Raster, Simulator, Weights

BACKENDS: dict[str, type[Simulator]] = {"numba": Simulator}


def make_simulator(spec, weights: Weights | None = None, *, record: bool = False, backend: str = "numba") -> Simulator:
    """A simulator of ``spec`` (a :class:`~dmsnn.model.NetworkSpec`) on ``backend`` (one of :data:`BACKENDS`)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {sorted(BACKENDS)}, got {backend!r}")
    return BACKENDS[backend](spec, weights, record=record)


__all__ = ["BACKENDS", "Raster", "Simulator", "Weights", "make_simulator"]
