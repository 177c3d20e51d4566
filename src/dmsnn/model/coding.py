"""Gaussian population coding (eq. alpha_i) and central-neuron voting decoding (eq. psi_est)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PopulationCode:
    """A 1-D population code: ``size`` neurons with centres evenly spread over [lo, hi].

    The tuning width is ``sigma = width_steps * (hi - lo) / (size - 1)`` (value units),
    i.e. a fixed number of grid steps; the paper only says sigma follows from N and the
    range, so the number of steps is a documented parameter (``network.tuning_width_steps``).
    """

    lo: float
    hi: float
    size: int
    width_steps: float = 1.5

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lo) and np.isfinite(self.hi) and self.hi > self.lo):
            raise ValueError(f"code range must be finite with hi > lo, got [{self.lo}, {self.hi}]")
        if self.size < 2:
            raise ValueError(f"code size must be >= 2, got {self.size}")
        if not self.width_steps > 0:
            raise ValueError(f"width_steps must be > 0, got {self.width_steps}")

    @property
    def centers(self) -> np.ndarray:
        """Preferred values psi_c of the neurons, shape (size,)."""
        return np.linspace(self.lo, self.hi, self.size)

    @property
    def sigma(self) -> float:
        """Tuning-curve standard deviation in value units."""
        return self.width_steps * (self.hi - self.lo) / (self.size - 1)

    def encode(self, value: float | np.ndarray) -> np.ndarray:
        """Activation alpha_i in [0, 1] of each neuron; values are clipped to [lo, hi].

        A scalar gives shape (size,); an array of shape (k,) gives (k, size).
        """
        x = np.clip(np.asarray(value, dtype=float), self.lo, self.hi)
        return np.exp(-((x[..., None] - self.centers) ** 2) / (2.0 * self.sigma**2))

    def decode(self, activity: np.ndarray) -> float:
        """Central-neuron voting: sum(psi_i a_i) / sum(a_i); NaN when the bundle is silent."""
        act = np.asarray(activity, dtype=float)
        total = act.sum()
        if total <= 0:
            return float("nan")
        return float(act @ self.centers / total)
