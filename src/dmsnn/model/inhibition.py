"""Distance-dependent lateral inhibition inside an output bundle (paper eq. 3)."""

from __future__ import annotations

import numpy as np


def lateral_inhibition(size: int, sigma_n: float, gain: float) -> np.ndarray:
    """Non-plastic weights W[k, j] = gain * (exp(-(k - j)^2 / (sigma_n N)^2) - 1).

    Zero on the diagonal and for close neighbours, approaching ``-gain`` for distant
    neurons: a soft winner-take-all that keeps the decoded output continuous. The paper
    gives the kernel but not ``sigma_n`` nor an overall gain; both are parameters
    (``network.inhibition``). ``W[k, j]`` is the current (model units, one 1 ms pulse)
    that a spike of neuron ``k`` adds to neuron ``j``.
    """
    if size < 1 or sigma_n <= 0 or gain < 0:
        raise ValueError(f"need size >= 1, sigma_n > 0, gain >= 0; got {size}, {sigma_n}, {gain}")
    k = np.arange(size)
    dist2 = (k[:, None] - k[None, :]) ** 2
    return gain * (np.exp(-dist2 / (sigma_n * size) ** 2) - 1.0)
