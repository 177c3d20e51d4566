"""Fast input encoding for the control loop: all 1-D input bundles in one vector expression."""

from __future__ import annotations

import numpy as np

from ..model.network import NetworkSpec


class InputEncoder:
    """Maps a vector of input-bundle values (in ``spec.inputs`` order) to input currents.

    Equivalent to ``spec.input_currents`` for 1-D bundles, but precomputes centres, widths
    and scales so that one control step costs a single exp over the input neurons.
    """

    def __init__(self, spec: NetworkSpec) -> None:
        if any(len(b.codes) != 1 for b in spec.inputs):
            raise ValueError("InputEncoder handles 1-D input bundles only")
        codes = [b.codes[0] for b in spec.inputs]
        sizes = [c.size for c in codes]
        self._var = np.repeat(np.arange(len(codes)), sizes)
        self._centers = np.concatenate([c.centers for c in codes])
        self._inv2s2 = np.repeat([1.0 / (2.0 * c.sigma**2) for c in codes], sizes)
        self._scale = np.repeat([spec.drive.input_current * b.neuron.bifurcation_current for b in spec.inputs], sizes)
        self._lo = np.array([c.lo for c in codes])
        self._hi = np.array([c.hi for c in codes])

    def __call__(self, values: np.ndarray) -> np.ndarray:
        x = np.clip(values, self._lo, self._hi)[self._var]
        return self._scale * np.exp(-((x - self._centers) ** 2) * self._inv2s2)
