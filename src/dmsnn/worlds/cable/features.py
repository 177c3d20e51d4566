"""Shape features of a contour sampled at n points equally spaced in arc length (rho = i / (n - 1) in [0, 1]).

:class:`FourierFeatures` fits x(rho) and z(rho) each by sum_{k=0..N} a_k cos(pi k rho), least squares: the Fourier
series of the curve traced out and back (its even extension), as an open curve is parametrised for Fourier-based
shape servoing (Navarro-Alarcon & Liu, IEEE T-RO 2018). :class:`PointFeatures` are the contour's points at fixed
rho. Both give a vector in m, x components first, then z.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...errors import ConfigError
from .geometry import check_curve


class FourierFeatures:
    """The cosine-series coefficients a_0..a_N of x(rho) and z(rho): dim 2 (N + 1), m."""

    unit = "m"

    def __init__(self, n_harmonics: int) -> None:
        if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, int) or not 0 <= n_harmonics <= 50:
            raise ConfigError(f"n_harmonics must be an integer in [0, 50]; got {n_harmonics!r}")
        self.n_harmonics = n_harmonics
        self.dim = 2 * (n_harmonics + 1)
        self.names = tuple(f"a{k}_{axis}" for axis in ("x", "z") for k in range(n_harmonics + 1))
        self._pinv: dict[int, np.ndarray] = {}

    @staticmethod
    def basis(rho: np.ndarray, n_harmonics: int) -> np.ndarray:
        """The (len(rho), N + 1) matrix cos(pi k rho)."""
        return np.cos(np.pi * np.outer(np.asarray(rho, dtype=float), np.arange(n_harmonics + 1)))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The features (dim,) of ``points`` (n, 2), m; ConfigError if n points cannot fix N + 1 coefficients."""
        pts = check_curve("contour", points)
        n = pts.shape[0]
        if n < self.n_harmonics + 1:
            raise ConfigError(
                f"n_harmonics = {self.n_harmonics} needs at least {self.n_harmonics + 1} contour points; got {n}"
            )
        pinv = self._pinv.get(n)
        if pinv is None:
            pinv = self._pinv[n] = np.linalg.pinv(self.basis(np.linspace(0.0, 1.0, n), self.n_harmonics))
        return (pinv @ pts).T.ravel()

    def reconstruct(self, features: np.ndarray, n_points: int) -> np.ndarray:
        """The curve (n_points, 2) of ``features``, m, at rho equally spaced in [0, 1]."""
        a = np.asarray(features, dtype=float)
        if a.shape != (self.dim,):
            raise ConfigError(f"features must have shape ({self.dim},); got {a.shape}")
        b = self.basis(np.linspace(0.0, 1.0, n_points), self.n_harmonics)
        return b @ a.reshape(2, -1).T


class PointFeatures:
    """The contour's points at arc-length fractions ``rho``, interpolated: (x at each rho, then z), m."""

    unit = "m"

    def __init__(self, rho: Sequence[float] = (0.25, 0.5, 0.75)) -> None:
        r = np.asarray(rho, dtype=float)
        if r.ndim != 1 or r.size == 0 or not np.all((r >= 0) & (r <= 1)) or np.any(np.diff(r) <= 0):
            raise ConfigError(f"rho must be increasing arc-length fractions in [0, 1]; got {list(rho)!r}")
        self.rho = r
        self.dim = 2 * r.size
        tags = [f"p{round(100 * v):d}" for v in r]
        self.names = tuple(f"{t}_{axis}" for axis in ("x", "z") for t in tags)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The features (dim,) of ``points`` (n, 2), m."""
        pts = check_curve("contour", points)
        grid = np.linspace(0.0, 1.0, pts.shape[0])
        return np.concatenate([np.interp(self.rho, grid, pts[:, 0]), np.interp(self.rho, grid, pts[:, 1])])
