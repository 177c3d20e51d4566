"""The STDP step written a second time, vectorised with NumPy, for the reference backend.

Independent of the Numba kernel (:func:`dmsnn.engine.kernels.stdp_update`): pairs come from
a broadcast of post against pre spike times instead of per-neuron loops, the nearest pre
spike of each part of the window from a sort. It applies the same rule to one iteration's
raster (see that kernel's docstring), and sums the changes in the same order, so the two
agree to the last bit on the weight changes; the budget rescaling may differ by rounding
(the kernel tracks column sums incrementally).
"""

from __future__ import annotations

import numpy as np

from .base import PlasticityRule


def stdp_step(
    rule: PlasticityRule, n_in: int, exc: np.ndarray, inh: np.ndarray, steps: np.ndarray, neurons: np.ndarray
) -> int:
    """Update the (n_in, n_outputs) weights ``exc`` and ``inh`` in place from one run's raster; return the number
    of synapse pairs changed.

    Neurons below ``n_in`` are inputs; ``steps`` and ``neurons`` (time order) are the run's spikes.
    """
    table = rule.table
    half = (len(table) - 1) // 2
    is_pre = neurons < n_in
    pre_t, pre_n = steps[is_pre], neurons[is_pre]
    post_t, post_n = steps[~is_pre], neurons[~is_pre] - n_in
    dw = np.zeros_like(exc)
    if pre_t.size and post_t.size:
        d = post_t[:, None] - pre_t[None, :]
        a, b = np.nonzero(np.abs(d) <= half)  # (post spike, pre spike) pairs, post-major, pre in time order
        dd = d[a, b]
        val = table[dd + half]
        if rule.nearest:
            parts = [_nearest(a, pre_n[b], np.abs(dd), val, sel) for sel in (val > 0, val < 0)]
            a, i, val = _per_post_spike(*parts)
        else:
            i = pre_n[b]
        np.add.at(dw, (i, post_n[a]), val)  # sequential, in post-spike then pre-spike time order
    return _apply(rule, exc, inh, dw, np.unique(pre_n), np.unique(post_n))


def _nearest(
    a: np.ndarray, i: np.ndarray, dist: np.ndarray, val: np.ndarray, sel: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each (post spike, pre neuron) among pairs ``sel``: the value of the pair at the smallest distance
    (the earliest such pre spike on ties, as the kernel's scan keeps it)."""
    a, i, dist, val = a[sel], i[sel], dist[sel], val[sel]
    order = np.lexsort((np.arange(len(a)), dist, i, a))
    a, i, val = a[order], i[order], val[order]
    first = np.ones(len(a), bool)
    first[1:] = (a[1:] != a[:-1]) | (i[1:] != i[:-1])
    return a[first], i[first], val[first]


def _per_post_spike(
    pos: tuple[np.ndarray, np.ndarray, np.ndarray], neg: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """val_pos + val_neg of each (post spike, pre neuron), sorted by post spike then pre neuron."""
    a = np.concatenate([pos[0], neg[0]])
    i = np.concatenate([pos[1], neg[1]])
    keys, inverse = np.unique(np.stack([a, i]), axis=1, return_inverse=True)
    vp = np.zeros(keys.shape[1])
    vn = np.zeros(keys.shape[1])
    vp[inverse[: len(pos[0])]] = pos[2]
    vn[inverse[len(pos[0]) :]] = neg[2]
    return keys[0], keys[1], vp + vn


def _apply(
    rule: PlasticityRule, exc: np.ndarray, inh: np.ndarray, dw: np.ndarray, pre: np.ndarray, post: np.ndarray
) -> int:
    """Clip the changed pairs, then the per-output (spiking outputs) and per-input (spiking inputs) budgets; return
    the number of pairs changed."""
    changed = dw != 0.0
    exc[changed] = np.clip(exc[changed] + dw[changed], 0.0, rule.c_e)
    inh[changed] = np.clip(inh[changed] + rule.inh_sign * dw[changed], rule.c_i, 0.0)
    if rule.budget > 0.0 and post.size:
        total = np.cumsum(exc[:, post] - inh[:, post], axis=0)[-1]  # sequential sum, as the kernel's loop
        over = total > rule.budget
        cols = post[over]
        scale = rule.budget / total[over]
        exc[:, cols] *= scale
        inh[:, cols] *= scale
    if rule.row_budget > 0.0 and pre.size:
        total = np.cumsum(exc[pre] - inh[pre], axis=1)[:, -1]
        over = total > rule.row_budget
        rows = pre[over]
        scale = (rule.row_budget / total[over])[:, None]
        exc[rows] *= scale
        inh[rows] *= scale
    return int(np.count_nonzero(changed))
