"""The synapses: a spike of neuron i at step t adds its row of weights to its targets' currents at step t + 1 only
(a one-step current pulse). Only rows of neurons that spiked are touched."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")  # called every step: a real call would cost more than its loop
def propagate(
    pulses: np.ndarray,
    w_net: np.ndarray,
    lateral: np.ndarray,
    out_lo: np.ndarray,
    out_hi: np.ndarray,
    n_in: int,
    spk_i: np.ndarray,
    first: int,
    last: int,
) -> None:
    """Pulses for the next step from the spikes ``spk_i[first:last]`` into ``pulses`` (the outputs' pending
    currents, a view from the first output): an input's row of ``w_net``, an output's lateral row inside its
    bundle (``out_lo/out_hi``: :class:`Topology`)."""
    n_out = w_net.shape[1]
    for f in range(first, last):
        i = spk_i[f]
        if i < n_in:
            row_pulses(pulses, w_net, i, 0, n_out)
        else:
            lateral_pulses(pulses, lateral, out_lo, out_hi, i - n_in, 0)


@njit(cache=True, inline="always")
def row_pulses(pulses: np.ndarray, w_net: np.ndarray, i: int, lo: int, m: int) -> None:
    """Input ``i``'s pulses to the ``m`` outputs from output ``lo`` on (``pulses``: a view from output ``lo``)."""
    row = w_net[i, lo : lo + m]
    for j in range(m):
        pulses[j] += row[j]


@njit(cache=True, inline="always")
def lateral_pulses(
    pulses: np.ndarray, lateral: np.ndarray, out_lo: np.ndarray, out_hi: np.ndarray, o: int, lo: int
) -> None:
    """Output ``o``'s lateral pulses inside its bundle (``pulses``: a view from output ``lo``, which holds the
    bundle)."""
    for j in range(out_lo[o], out_hi[o]):
        pulses[j - lo] += lateral[o, j]
