"""STDP from one iteration's raster, in parts of the spiking outputs and inputs, and a training batch.

Each post spike pairs with the pre spikes within the rule's window (nearest on each side, or all), the changes
summed over the raster and applied once at its end, then clipped and capped by the budgets (:mod:`.budget`).
:mod:`dmsnn.engine.stdp_numpy` is the same rule written again, independently, for the Brian2 backend.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..base import PlasticityRule
from .budget import Weights4, cap_column, cap_rows
from .integrate import Topology, run_steps
from .parts import even_parts, part_count
from .weights import Plasticity


@njit(cache=True)
def stdp_update(
    net: Topology,
    plast: Plasticity,
    spk_t: np.ndarray,
    spk_i: np.ndarray,
    ns: int,
    work: np.ndarray,
    threads: int | None,
) -> int:
    """Apply STDP for all pre/post pairs of one raster; return the number of synapse pairs changed.

    ``plast`` (:class:`~.weights.Plasticity`) holds the weights and the rule. ``table[k]`` is the weight
    change for Dt = t_post - t_pre = k - K steps (|Dt| <= K).
    With ``nearest`` each post spike pairs, per presynaptic neuron, with its nearest pre
    spike in the potentiating part (table > 0) and its nearest in the depressing part
    (table < 0); otherwise with every pre spike in the window. Changes are summed over
    the raster, then added to ``w_exc`` (clipped to [0, c_e]) and ``inh_sign`` times to
    ``w_inh`` (clipped to [c_i, 0]). With ``budget`` > 0, each touched output neuron's
    incoming weights are rescaled so that sum |w_exc| + |w_inh| <= budget; with
    ``row_budget`` > 0, each presynaptic neuron that spiked has its outgoing weights
    rescaled so that their sum of magnitudes <= row_budget (applied after the column
    budget). ``w_net``
    (= w_exc + w_inh) and ``colsum`` (= column sums of |w_exc| + |w_inh|) are kept in
    step with every change, so the budget test costs O(changes), not O(n_in).
    ``work``: (n_neurons,) int64, all 0, and left so (:func:`_by_neuron`).

    Every step but the raster's grouping works on one output column, or one input's gains, at a time, so it
    runs in ``threads`` parts of those, or in one for None (:func:`_post_updates`, :func:`~.budget.cap_rows`,
    :func:`_nearest_gains`), each column's numbers computed in the same order whatever the parts.
    """
    n_in = net.n_in
    table, nearest, _, _, _, _, row_budget = plast.rule
    neurons, lo, hi, times = _by_neuron(spk_t, spk_i, ns, work)
    npre = np.searchsorted(neurons, n_in)  # the spiking inputs come first, in index order, then the outputs
    grouped = (neurons, lo, hi, times, npre)
    gain = _nearest_gains(table, nearest, grouped, spk_t, spk_i, ns, n_in, threads)
    weights = (plast.w_exc, plast.w_inh, plast.w_net, plast.colsum)  # flat: a parallel region takes no nesting
    posts = npre + even_parts(neurons.shape[0] - npre, part_count(threads))  # the spiking outputs, in parts
    if threads is None:
        changed = _post_updates(n_in, weights, plast.rule, grouped, gain, posts[0], posts[1])
    else:
        changed = _run_post_updates(n_in, weights, plast.rule, grouped, gain, posts)
    if row_budget > 0.0:
        cap_rows(weights, neurons[:npre], row_budget, threads)
    return changed


@njit(cache=True, parallel=True)
def _run_post_updates(
    n_in: int,
    weights: Weights4,
    rule: PlasticityRule,
    grouped: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
    gain: np.ndarray,
    posts: np.ndarray,
) -> int:
    """:func:`_post_updates` on each part ``posts[p]:posts[p + 1]`` of the spiking outputs, one per thread."""
    changed = 0
    for p in prange(posts.shape[0] - 1):
        changed += _post_updates(n_in, weights, rule, grouped, gain, posts[p], posts[p + 1])
    return changed


@njit(cache=True, inline="always")
def _post_updates(
    n_in: int,
    weights: Weights4,
    rule: PlasticityRule,
    grouped: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
    gain: np.ndarray,
    first: int,
    last: int,
) -> int:
    """The pair changes, clipping and column budget (:func:`stdp_update`) of the spiking outputs
    ``neurons[first:last]`` (``weights``: :class:`~.weights.Plasticity`'s four arrays; ``grouped``: :func:`_by_neuron`'s
    groups and the number of spiking inputs); returns the number of synapse pairs changed. Touches those
    outputs' columns only."""
    w_exc, w_inh, w_net, colsum = weights
    table, nearest, c_e, c_i, inh_sign, budget, _ = rule
    half = (table.shape[0] - 1) // 2
    neurons, lo, hi, times, npre = grouped
    changed = 0
    for g in range(first, last):  # outputs that spiked, in index order
        jo = neurons[g] - n_in
        for pi in range(npre):
            i = neurons[pi]
            dw = 0.0
            for a in range(lo[g], hi[g]):
                tp = times[a]
                if nearest:
                    dw += gain[pi, tp]
                    continue
                for b in range(lo[pi], hi[pi]):
                    d = tp - times[b]
                    ad = d if d >= 0 else -d
                    if ad <= half:
                        dw += table[d + half]
            if dw != 0.0:
                changed += 1
                old_e = w_exc[i, jo]
                old_i = w_inh[i, jo]
                we = min(max(old_e + dw, 0.0), c_e)
                wi = min(max(old_i + inh_sign * dw, c_i), 0.0)
                w_exc[i, jo] = we
                w_inh[i, jo] = wi
                w_net[i, jo] = we + wi
                colsum[jo] += (we - old_e) - (wi - old_i)
        cap_column(weights, jo, n_in, budget)
    return changed


@njit(cache=True)
def _by_neuron(
    spk_t: np.ndarray, spk_i: np.ndarray, ns: int, work: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The raster grouped by neuron: (the neurons that spiked, in index order; the first and one past the last
    index of each one's spikes in ``times``; ``times``, each neuron's spike steps in time order). ``work``
    ((n_neurons,) int64, all 0) counts, then places, each neuron's spikes, and is set back to 0: the work
    follows the spikes, not the size of the network."""
    neurons = np.empty(ns, dtype=np.int64)
    nd = 0
    for s in range(ns):
        i = spk_i[s]
        if work[i] == 0:
            neurons[nd] = i
            nd += 1
        work[i] += 1
    neurons = np.sort(neurons[:nd])
    lo = np.empty(nd, dtype=np.int64)
    hi = np.empty(nd, dtype=np.int64)
    at = 0
    for g in range(nd):
        i = neurons[g]
        lo[g] = at
        at += work[i]
        hi[g] = at
        work[i] = lo[g]  # from here on: where the neuron's next spike goes
    times = np.empty(ns, dtype=np.int64)
    for s in range(ns):  # the raster is in time order, so each neuron's spikes are too
        i = spk_i[s]
        times[work[i]] = spk_t[s]
        work[i] += 1
    for g in range(nd):
        work[neurons[g]] = 0
    return neurons, lo, hi, times


@njit(cache=True)
def _nearest_gains(
    table: np.ndarray,
    nearest: bool,
    grouped: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
    spk_t: np.ndarray,
    spk_i: np.ndarray,
    ns: int,
    n_in: int,
    threads: int | None,
) -> np.ndarray:
    """With ``nearest``: ``gain[p, t]``, what a post spike at step t gains from the p-th spiking input (its spikes
    ``times[lo[p]:hi[p]]``; ``grouped``: :func:`_by_neuron`'s groups and the number of spiking inputs): its
    nearest pre spike in the potentiating part of ``table`` plus its nearest in the depressing part, ties to the
    earlier spike, at every step t an output spiked (elsewhere 0, unused). It depends on the pre neuron and t
    only, so :func:`stdp_update` computes it once per pair (neuron, t) instead of once per synapse and post
    spike; each synapse then adds the same numbers in the same order. The inputs run in ``threads`` parts
    (:func:`_gain_rows`). Without ``nearest``: empty."""
    if not nearest or ns == 0:
        return np.zeros((0, 0))
    npre = grouped[4]
    t_end = spk_t[ns - 1] + 1  # the raster is in time order
    post_at = np.zeros(t_end, dtype=np.bool_)
    for s in range(ns):
        if spk_i[s] >= n_in:
            post_at[spk_t[s]] = True
    gain = np.zeros((npre, t_end))
    if threads is None:
        _gain_rows(table, grouped, post_at, gain, 0, npre)
    else:
        _run_gain_rows(table, grouped, post_at, gain, even_parts(npre, threads))
    return gain


@njit(cache=True, parallel=True)
def _run_gain_rows(
    table: np.ndarray,
    grouped: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
    post_at: np.ndarray,
    gain: np.ndarray,
    parts: np.ndarray,
) -> None:
    """:func:`_gain_rows` on each part ``parts[p]:parts[p + 1]`` of the spiking inputs, one per thread."""
    for p in prange(parts.shape[0] - 1):
        _gain_rows(table, grouped, post_at, gain, parts[p], parts[p + 1])


@njit(cache=True, inline="always")
def _gain_rows(
    table: np.ndarray,
    grouped: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
    post_at: np.ndarray,
    gain: np.ndarray,
    first: int,
    last: int,
) -> None:
    """Rows ``first .. last - 1`` of :func:`_nearest_gains`'s ``gain`` (``post_at[t]``: whether an output spiked
    at step t)."""
    _, lo, hi, times, _ = grouped
    half = (table.shape[0] - 1) // 2
    t_end = post_at.shape[0]
    best_pos = np.empty(t_end, dtype=np.int64)  # per step: |Dt| of the nearest pre spike so far, and its value
    best_neg = np.empty(t_end, dtype=np.int64)
    val_pos = np.empty(t_end)
    val_neg = np.empty(t_end)
    for p in range(first, last):
        best_pos[:] = half + 1
        best_neg[:] = half + 1
        val_pos[:] = 0.0
        val_neg[:] = 0.0
        for b in range(lo[p], hi[p]):  # each pre spike, over the steps within the window of it, in
            tb = times[b]  # time order: a later spike replaces only a strictly nearer one (ties: the earlier)
            for tp in range(max(tb - half, 0), min(tb + half + 1, t_end)):
                d = tp - tb
                ad = d if d >= 0 else -d
                val = table[d + half]
                if val > 0.0 and ad < best_pos[tp]:
                    best_pos[tp] = ad
                    val_pos[tp] = val
                elif val < 0.0 and ad < best_neg[tp]:
                    best_neg[tp] = ad
                    val_neg[tp] = val
        for tp in range(t_end):
            if post_at[tp]:
                gain[p, tp] = val_pos[tp] + val_neg[tp]


@njit(cache=True)
def train_batch(
    net: Topology,
    plast: Plasticity,
    v: np.ndarray,
    u: np.ndarray,
    syn: np.ndarray,
    ext_batch: np.ndarray,
    n_steps: int,
    spike_counts: np.ndarray,
    settled_at: np.ndarray,
    spk_t: np.ndarray,
    spk_i: np.ndarray,
    scratch: np.ndarray,
    work: np.ndarray,
    threads: int | None,
) -> None:
    """Run one training iteration per row of ``ext_batch`` (run_steps, then stdp_update).

    ``spike_counts[k, i]`` receives the spikes of neuron i during iteration k; ``settled_at``: as in
    :func:`run_steps`; ``spk_t``/``spk_i``/``scratch``: its raster buffers and scratch (at least ``n_steps * n``
    entries each); ``work``: :func:`stdp_update`'s; ``threads``: :func:`run_steps`'s.
    """
    for k in range(ext_batch.shape[0]):
        ns = run_steps(net, v, u, syn, ext_batch[k], n_steps, plast.w_net, spk_t, spk_i, settled_at, scratch, threads)
        for s in range(ns):
            spike_counts[k, spk_i[s]] += 1
        stdp_update(net, plast, spk_t, spk_i, ns, work, threads)
