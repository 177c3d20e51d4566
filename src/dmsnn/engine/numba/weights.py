"""The plastic weights as the kernels keep them, and online learning's copy of weight lines between networks."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..base import PlasticityRule


class Plasticity(NamedTuple):
    """The plastic weights (updated in place), kept-in-step derived arrays, and the STDP rule's constants."""

    w_exc: np.ndarray  # (n_in, n_out) in [0, c_e]
    w_inh: np.ndarray  # (n_in, n_out) in [c_i, 0]
    w_net: np.ndarray  # w_exc + w_inh
    colsum: np.ndarray  # (n_out,) column sums of |w_exc| + |w_inh|
    rule: PlasticityRule


@njit(cache=True)
def copy_weight_lines(
    into: Plasticity, source_exc: np.ndarray, source_inh: np.ndarray, rows: np.ndarray, cols: np.ndarray, scale: float
) -> None:
    """``into``'s weights on the input ``rows``, then on the output ``cols``, set to ``scale`` x the source's, in
    one pass that keeps ``w_net`` and ``colsum`` in step (``colsum`` as a running sum: its last bits may differ
    from a fresh column sum's; only a per-output budget reads it, and that recomputes the exact sum first)."""
    w_exc, w_inh, w_net, colsum = into.w_exc, into.w_inh, into.w_net, into.colsum
    n_in, n_out = w_exc.shape
    for r in rows:
        e_row, i_row, n_row = w_exc[r], w_inh[r], w_net[r]
        se, si = source_exc[r], source_inh[r]
        for j in range(n_out):
            we = scale * se[j]
            wi = scale * si[j]
            colsum[j] += (we - wi) - (e_row[j] - i_row[j])
            e_row[j] = we
            i_row[j] = wi
            n_row[j] = we + wi
    for j in cols:
        total = 0.0
        for i in range(n_in):
            we = scale * source_exc[i, j]
            wi = scale * source_inh[i, j]
            w_exc[i, j] = we
            w_inh[i, j] = wi
            w_net[i, j] = we + wi
            total += we - wi
        colsum[j] = total
