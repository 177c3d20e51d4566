"""Simulation engine: runs a network description with Numba kernels."""

from .simulator import Raster, Simulator, Weights

__all__ = ["Raster", "Simulator", "Weights"]
