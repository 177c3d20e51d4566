"""The weight budgets after each STDP update: a cap on each output's incoming and each input's outgoing sum |w|.

Both rescale a line of weights by budget / sum when its sum of magnitudes is over the budget, keeping ``w_net``
and ``colsum`` in step (:class:`~.weights.Plasticity`); the per-input cap runs after the per-output one
(:func:`~.stdp.stdp_update`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .parts import even_parts

Weights4 = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # w_exc, w_inh, w_net, colsum


@njit(cache=True)  # called, not inlined: inlined into the threads' parallel loop, it left colsum wrong
def cap_column(weights: Weights4, jo: int, n_in: int, budget: float) -> None:
    """Rescale output ``jo``'s incoming weights so that their sum |w_exc| + |w_inh| <= ``budget``, when its running
    ``colsum`` says it may be over; ``colsum[jo]`` is then set to the exact sum, so that rounding in it never
    accumulates."""
    w_exc, w_inh, w_net, colsum = weights
    if budget > 0.0 and colsum[jo] > budget:
        total = 0.0  # exact sum before rescaling
        for i in range(n_in):
            total += w_exc[i, jo] - w_inh[i, jo]
        if total > budget:
            scale = budget / total
            for i in range(n_in):
                w_exc[i, jo] *= scale
                w_inh[i, jo] *= scale
                w_net[i, jo] = w_exc[i, jo] + w_inh[i, jo]
            total = budget
        colsum[jo] = total


@njit(cache=True, inline="always")
def cap_rows(weights: Weights4, pre: np.ndarray, row_budget: float, threads: int | None) -> None:
    """Rescale the outgoing weights of each input of ``pre`` (those that spiked) whose sum |w_exc| + |w_inh| is over
    ``row_budget``, in ``threads`` parts of the output columns (None: one)."""
    w_exc, w_inh = weights[0], weights[1]
    n_out = w_exc.shape[1]
    totals = _row_totals(w_exc, w_inh, pre)
    over = totals > row_budget
    rows, scales = pre[over], row_budget / totals[over]
    if threads is None:
        _scale_rows(weights, rows, scales, 0, n_out)
    else:
        _run_scale_rows(weights, rows, scales, even_parts(n_out, threads))


@njit(cache=True, parallel=True)
def _run_scale_rows(
    weights: Weights4,
    rows: np.ndarray,
    scales: np.ndarray,
    cols: np.ndarray,
) -> None:
    """:func:`_scale_rows` on each part ``cols[p]:cols[p + 1]`` of the output columns, one per thread."""
    for p in prange(cols.shape[0] - 1):
        _scale_rows(weights, rows, scales, cols[p], cols[p + 1])


@njit(cache=True, inline="always")
def _scale_rows(
    weights: Weights4,
    rows: np.ndarray,
    scales: np.ndarray,
    lo: int,
    hi: int,
) -> None:
    """The per-input cap's rescaling (:func:`cap_rows`): input ``rows[r]``'s weights to outputs ``lo .. hi - 1``
    times ``scales[r]``, rows in order, keeping ``w_net`` and ``colsum`` in step."""
    w_exc, w_inh, w_net, colsum = weights
    for r in range(rows.shape[0]):
        i, scale = rows[r], scales[r]
        for jo in range(lo, hi):
            old = w_exc[i, jo] - w_inh[i, jo]
            w_exc[i, jo] *= scale
            w_inh[i, jo] *= scale
            w_net[i, jo] = w_exc[i, jo] + w_inh[i, jo]
            colsum[jo] -= old * (1.0 - scale)


@njit(cache=True)
def _row_totals(w_exc: np.ndarray, w_inh: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """sum |w_exc| + |w_inh| of each of ``rows``, each summed in column order as a loop over one row would; four
    rows at a time, so that four independent sums hide the latency of each addition (a sum over one row waits on
    its previous addition at every column: it cannot be vectorised without changing its rounding)."""
    n_rows, n_out = rows.shape[0], w_exc.shape[1]
    out = np.empty(n_rows)
    r = 0
    while r < n_rows:
        a, b, c, d = rows[r], rows[min(r + 1, n_rows - 1)], rows[min(r + 2, n_rows - 1)], rows[min(r + 3, n_rows - 1)]
        ta = tb = tc = td = 0.0
        for jo in range(n_out):
            ta += w_exc[a, jo] - w_inh[a, jo]
            tb += w_exc[b, jo] - w_inh[b, jo]
            tc += w_exc[c, jo] - w_inh[c, jo]
            td += w_exc[d, jo] - w_inh[d, jo]
        for s, total in enumerate((ta, tb, tc, td)):
            if r + s < n_rows:
                out[r + s] = total
        r += 4
    return out
