"""Neuron integration: the steps of a run, on the settled path (one layer after the other) or the dense loop.

Integration scheme (per time step ``dt``): the total current I = external + synaptic pulses received from spikes
of the previous step; v advances by ``substeps`` forward-Euler sub-steps of dt/substeps (stopping early once v
reaches threshold), then u advances by one Euler step of dt, then a neuron at threshold spikes and is reset
(v <- the model's reset value, u <- u + its jump). This is NeMo's scheme (the simulator the paper used) with 4
sub-steps of 0.25 ms. The v sub-step and the u step are each population's model's (:mod:`.neurons`, picked by
the type of its tag in :class:`Topology` when the kernels compile); the threshold and the reset are shared.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .neurons import one_model, u_step, v_substep
from .neurons.izhikevich import Izhikevich
from .parts import bundle_groups, even_parts, merge_step, part_count
from .propagate import lateral_pulses, propagate, row_pulses

SETTLE_CHECK_STEPS = 8  # _run_active looks for settled inputs at the end of every 8th step of a run (docs/engine.md)


class Topology(NamedTuple):
    """The fixed structure of a built network, as the kernels take it."""

    params: np.ndarray  # (5, n): the model's four numbers (a, b, c, d for Izhikevich), then the threshold (mV)
    n_in: int  # neurons 0..n_in-1 are inputs, the rest outputs
    lateral: np.ndarray  # (n_out, n_out) lateral weights inside output bundles
    out_lo: np.ndarray  # (n_out,) first output index of each output neuron's bundle
    out_hi: np.ndarray  # (n_out,) one past its last
    dt: float  # ms per step
    substeps: int  # Euler sub-steps of v per step
    skip_settled: bool = True  # skip inputs settled in this run (exact: :func:`run_steps`); False: the dense loop
    in_neuron: IntEnum = Izhikevich.TAG  # the input neurons' model's tag (:mod:`.neurons`): its type picks their loops
    out_neuron: IntEnum = Izhikevich.TAG  # and the output neurons'
    rest_snap: float = 0.0  # mV: an input with no current this near rest in v and u is set to it (0: off)
    rest: np.ndarray = np.zeros((2, 0))  # (2, n_in): each input's resting (v, u), the snap's target


@njit(cache=True)
def run_steps(
    net: Topology,
    v: np.ndarray,
    u: np.ndarray,
    syn: np.ndarray,
    ext: np.ndarray,
    n_steps: int,
    w_net: np.ndarray,
    spk_t: np.ndarray,
    spk_i: np.ndarray,
    settled_at: np.ndarray,
    scratch: np.ndarray,
    threads: int | None,
) -> int:
    """Advance the network ``n_steps`` steps in place; return the number of spikes written.

    ``net`` holds the fixed structure (:class:`Topology`). ``w_net`` (n_in, n_out) is the summed
    excitatory + inhibitory weight of each input→output pair. ``spk_t``/``spk_i`` receive step index and
    neuron index of each spike, in time order (neuron order within a step); they must hold at least
    ``n_steps * n`` entries. ``net.out_lo/out_hi[k]`` give, for output neuron k, the output-index
    range of its own bundle (lateral targets).

    ``net.skip_settled`` picks :func:`_run_active` (``settled_at``: its record of settled inputs, kept between
    runs; NaN where an input is not settled; ``scratch``: its parts' spikes, at least ``n_steps * n`` entries)
    or :func:`_run_dense`; both give the same spikes and states, bit for bit. ``threads``: the settled path's
    parts, one per thread (None: one, and no thread started; see :mod:`dmsnn.engine.numba`).
    """
    if not net.skip_settled:
        return _run_dense(net, v, u, syn, ext, n_steps, w_net, spk_t, spk_i)
    return _run_active(net, v, u, syn, ext, n_steps, w_net, spk_t, spk_i, settled_at, scratch, threads)


@njit(cache=True, inline="always")
def _run_active(
    net: Topology,
    v: np.ndarray,
    u: np.ndarray,
    syn: np.ndarray,
    ext: np.ndarray,
    n_steps: int,
    w_net: np.ndarray,
    spk_t: np.ndarray,
    spk_i: np.ndarray,
    settled_at: np.ndarray,
    scratch: np.ndarray,
    threads: int | None,
) -> int:
    """:func:`run_steps` integrating only the inputs that are not settled, one layer after the other, each in
    ``threads`` parts (None: one).

    No synapse reaches an input neuron, so its current is ``ext[i]`` for a whole run and each of its steps is
    the same map of its state. Once a step leaves its (v, u) bit-identical without a spike, every later step
    under that current would too: it is settled, and ``settled_at[i]`` records the current. It is not
    integrated again until its current differs from that (bit for bit) or its state is set. The moving inputs
    are packed, in index order, so the inner loops stay contiguous.

    For the same reason the inputs run first, all ``n_steps`` steps, in chunks of the packed inputs
    (:func:`_input_chunk`). Then the outputs run, in groups of whole output bundles: the lateral weights stay
    inside a bundle, so a group needs only the inputs' spikes and its own (:func:`_output_group`). Each part
    keeps its spikes in its own stretch of ``scratch`` (at least ``n_steps * n`` entries); the raster is then
    put together step by step, inputs before outputs, each in index order. Every neuron sees the same operations
    in the same order as in one loop over both layers, so the spikes and states are the same bits.
    """
    n_in, n = net.n_in, v.shape[0]
    pa, pb, pk = net.params[0], net.params[1], net.params[4]
    idx = np.empty(n_in, dtype=np.int64)  # the moving inputs, in index order
    k = 0
    for i in range(n_in):
        if not settled_at[i] == ext[i]:  # NaN: not settled
            settled_at[i] = np.nan
            idx[k] = i
            k += 1
    idx = idx[:k]
    chunks = even_parts(k, part_count(threads))  # input chunk c: packed inputs chunks[c] .. chunks[c + 1] - 1
    in_counts = np.zeros((chunks.shape[0] - 1, n_steps + 1), dtype=np.int64)  # chunk c's spikes before step t
    in_spk = scratch[: k * n_steps]  # chunk c's spikes from chunks[c] * n_steps on
    packed = (idx, v[idx], u[idx], ext[idx], pa[idx], pb[idx], pk[idx])  # their state, current and parameters
    if threads is None:
        _input_chunk(net, packed, (v, u, settled_at), n_steps, in_spk, in_counts[0])
    else:
        _run_inputs(net, packed, (v, u, settled_at), n_steps, chunks, in_spk, in_counts)
    groups = bundle_groups(net.out_lo, n - n_in, part_count(threads))  # group g: outputs groups[g] .. [g + 1] - 1
    out_counts = np.zeros((groups.shape[0] - 1, n_steps + 1), dtype=np.int64)
    out_spk = scratch[n_in * n_steps : n * n_steps]  # group g's spikes from groups[g] * n_steps on
    state, inputs = (v, u, syn, ext), (in_spk, chunks, in_counts)
    if threads is None:
        _output_group(net, state, n_steps, w_net, inputs, 0, n - n_in, out_spk, out_counts[0])
    else:
        _run_outputs(net, state, n_steps, w_net, inputs, groups, out_spk, out_counts)
    ns = 0
    for t in range(n_steps):
        ns = merge_step(t, in_spk, chunks, in_counts, spk_t, spk_i, ns)
        ns = merge_step(t, out_spk, groups, out_counts, spk_t, spk_i, ns)
    return ns


@njit(cache=True, parallel=True)
def _run_inputs(
    net: Topology,
    packed: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    home: tuple[np.ndarray, np.ndarray, np.ndarray],
    n_steps: int,
    chunks: np.ndarray,
    in_spk: np.ndarray,
    counts: np.ndarray,
) -> None:
    """:func:`_input_chunk` on each chunk ``chunks[c]:chunks[c + 1]`` of the packed inputs, one per thread."""
    idx, vm, um, em, am, bm, km = packed
    for c in prange(chunks.shape[0] - 1):
        lo, hi = chunks[c], chunks[c + 1]
        part = (idx[lo:hi], vm[lo:hi], um[lo:hi], em[lo:hi], am[lo:hi], bm[lo:hi], km[lo:hi])
        _input_chunk(net, part, home, n_steps, in_spk[lo * n_steps : hi * n_steps], counts[c])


@njit(cache=True, parallel=True)
def _run_outputs(
    net: Topology,
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    n_steps: int,
    w_net: np.ndarray,
    inputs: tuple[np.ndarray, np.ndarray, np.ndarray],
    groups: np.ndarray,
    out_spk: np.ndarray,
    counts: np.ndarray,
) -> None:
    """:func:`_output_group` on each group ``groups[g]:groups[g + 1]`` of the outputs, one per thread."""
    for g in prange(groups.shape[0] - 1):
        lo, hi = groups[g], groups[g + 1]
        _output_group(net, state, n_steps, w_net, inputs, lo, hi, out_spk[lo * n_steps :], counts[g])


@njit(cache=True, inline="always")
def _output_group(
    net: Topology,
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    n_steps: int,
    w_net: np.ndarray,
    inputs: tuple[np.ndarray, np.ndarray, np.ndarray],
    lo: int,
    hi: int,
    out: np.ndarray,
    counts: np.ndarray,
) -> None:
    """``n_steps`` steps of the outputs ``lo .. hi - 1`` (output indices; whole bundles; ``state``: the network's
    v, u, pending pulses and external currents), driven by the inputs' spikes (``inputs``: :func:`_run_active`'s
    chunks) and their own lateral pulses; their spikes' neuron indices go to ``out`` in time order, the number
    before step t to ``counts[t]``."""
    v, u, syn, ext = state
    n_in, dt, substeps = net.n_in, net.dt, net.substeps
    h = dt / substeps
    a, b, m = n_in + lo, n_in + hi, hi - lo  # views from the group's first neuron: loops from a constant 0
    vo, uo, eo, so = v[a:b], u[a:b], ext[a:b], syn[a:b]
    ao, bo, co, do, ko = (
        net.params[0][a:b],
        net.params[1][a:b],
        net.params[2][a:b],
        net.params[3][a:b],
        net.params[4][a:b],
    )
    cur = np.empty(m)
    in_spk, chunks, in_counts = inputs
    ns = 0
    for t in range(n_steps):
        counts[t] = ns
        _step_currents(cur, eo, so, 0, m)
        for _ in range(substeps):
            v_substep(net.out_neuron, vo, uo, cur, ao, bo, ko, h, m)
        u_step(net.out_neuron, uo, vo, ao, bo, dt, m)
        first = ns
        ns = _spikes(vo, uo, co, do, ko, m, a, out, ns)
        for c in range(in_counts.shape[0]):  # the pulses of this step's spikes, inputs first, in raster order
            at = chunks[c] * n_steps
            for s in range(in_counts[c, t], in_counts[c, t + 1]):
                row_pulses(so, w_net, in_spk[at + s], lo, m)
        for f in range(first, ns):
            lateral_pulses(so, net.lateral, net.out_lo, net.out_hi, out[f] - n_in, lo)
    counts[n_steps] = ns


@njit(cache=True, inline="always")
def _input_chunk(
    net: Topology,
    packed: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    home: tuple[np.ndarray, np.ndarray, np.ndarray],
    n_steps: int,
    out: np.ndarray,
    counts: np.ndarray,
) -> None:
    """``n_steps`` steps of the packed inputs (``packed``: their indices ``idx``, state ``vm``/``um``, current
    ``em``, parameters ``am``/``bm`` and threshold ``km``); their spikes' neuron indices go to ``out`` in time
    order, the number before step t to ``counts[t]``; their states, and the currents of those that settled,
    back to the network's arrays (``home``: ``v``, ``u`` and ``settled_at``).

    A settled input stays packed, marked ``done``, until more than an eighth of the packed ones are: its steps
    in between repeat its state, bit for bit, and moving the packed arrays at every settling cost more than
    those steps (docs/engine.md). Only the last of every :data:`SETTLE_CHECK_STEPS` steps is looked at: an input
    at its fixed point stays there, so finding it a few steps late changes nothing but work, and saving and
    comparing every input's state at every step cost about a tenth of an iteration."""
    idx, vm, um, em, am, bm, km = packed
    v, u, settled_at = home
    dt, substeps = net.dt, net.substeps
    h = dt / substeps
    pc, pd = net.params[2], net.params[3]
    snap, rest_v, rest_u = net.rest_snap, net.rest[0], net.rest[1]
    k = idx.shape[0]
    done = np.zeros(k, dtype=np.bool_)  # settled in this run, still packed until the next compaction
    n_done = 0
    v0 = np.empty(k)
    u0 = np.empty(k)
    ns = 0
    for t in range(n_steps):
        counts[t] = ns
        check = t % SETTLE_CHECK_STEPS == SETTLE_CHECK_STEPS - 1  # this step's end looks for settled inputs
        if check:
            v0[:k] = vm[:k]
            u0[:k] = um[:k]
        for _ in range(substeps):
            v_substep(net.in_neuron, vm, um, em, am, bm, km, h, k)
        u_step(net.in_neuron, um, vm, am, bm, dt, k)
        for m in range(k):
            spiked = vm[m] >= km[m]
            if spiked:
                i = idx[m]
                vm[m] = pc[i]
                um[m] += pd[i]
                out[ns] = i
                ns += 1
            if snap > 0.0:  # a select, not a branch: whether an input snaps is data the predictor cannot guess
                rv, ru = rest_v[idx[m]], rest_u[idx[m]]
                on = _snaps(vm[m], um[m], em[m], rv, ru, snap)
                vm[m] = rv if on else vm[m]
                um[m] = ru if on else um[m]
            if check and not spiked and not done[m] and vm[m] == v0[m] and um[m] == u0[m]:
                done[m] = True  # settled: its next steps repeat this state, so integrating it until the
                n_done += 1  # compaction below changes nothing
        if 8 * n_done > k:  # drop the settled inputs from the packed arrays, keeping index order
            kept = 0
            for m in range(k):
                if done[m]:
                    i = idx[m]
                    v[i] = vm[m]
                    u[i] = um[m]
                    settled_at[i] = em[m]
                    continue
                if kept < m:
                    idx[kept] = idx[m]
                    vm[kept] = vm[m]
                    um[kept] = um[m]
                    em[kept] = em[m]
                    am[kept] = am[m]
                    bm[kept] = bm[m]
                    km[kept] = km[m]
                    done[kept] = False
                kept += 1
            k = kept
            n_done = 0
    counts[n_steps] = ns
    for m in range(k):
        v[idx[m]] = vm[m]
        u[idx[m]] = um[m]
        if done[m]:
            settled_at[idx[m]] = em[m]


@njit(cache=True)
def _run_dense(
    net: Topology,
    v: np.ndarray,
    u: np.ndarray,
    syn: np.ndarray,
    ext: np.ndarray,
    n_steps: int,
    w_net: np.ndarray,
    spk_t: np.ndarray,
    spk_i: np.ndarray,
) -> int:
    """:func:`run_steps` integrating every neuron at every step (the loop of dmsnn <= 0.6)."""
    params, dt, substeps, n_in = net.params, net.dt, net.substeps, net.n_in
    n = v.shape[0]
    h = dt / substeps
    pa, pb, pk = params[0], params[1], params[4]
    tag_in, tag_out = net.in_neuron, net.out_neuron
    cur = np.empty(n)
    n_out = n - n_in  # the outputs, as views from the first (for the loops of a second model, and the pulses)
    vo, uo, co, so, ao, bo, ko = v[n_in:], u[n_in:], cur[n_in:], syn[n_in:], pa[n_in:], pb[n_in:], pk[n_in:]
    ns = 0
    for t in range(n_steps):
        _step_currents(cur, ext, syn, 0, n)  # an input's pending pulse is always 0: no synapse reaches it
        if one_model(tag_in, tag_out):  # one loop over all neurons: two short loops cost twice as much (dmsnn bench)
            for _ in range(substeps):
                v_substep(tag_in, v, u, cur, pa, pb, pk, h, n)
            u_step(tag_in, u, v, pa, pb, dt, n)
        else:
            for _ in range(substeps):
                v_substep(tag_in, v, u, cur, pa, pb, pk, h, n_in)
                v_substep(tag_out, vo, uo, co, ao, bo, ko, h, n_out)
            u_step(tag_in, u, v, pa, pb, dt, n_in)
            u_step(tag_out, uo, vo, ao, bo, dt, n_out)
        first = ns
        ns = _spikes(v, u, params[2], params[3], pk, n, 0, spk_i, ns)
        spk_t[first:ns] = t
        if net.rest_snap > 0.0:
            _snap_to_rest(v[:n_in], u[:n_in], ext[:n_in], net.rest[0], net.rest[1], net.rest_snap)
        propagate(so, w_net, net.lateral, net.out_lo, net.out_hi, n_in, spk_i, first, ns)
    return ns


# The loops both paths run over a contiguous range [lo, hi) of neurons, inlined so that each stays one
# vectorisable loop: the current of the step, a v sub-step, the u step, threshold and reset. Callers pass views
# that start at the range's first neuron and lo = 0, a constant once inlined: from a runtime lo, Numba cannot
# rule out a negative index, keeps its wrap-around test, and LLVM does not vectorise the loop (about 5 ns per
# neuron and sub-step instead of 1.4 on this machine; the same IEEE operations on each element either way).


@njit(cache=True, inline="always")
def _step_currents(cur: np.ndarray, ext: np.ndarray, syn: np.ndarray, lo: int, hi: int) -> None:
    """This step's current: external + the pulses of last step's spikes, which are then cleared."""
    for i in range(lo, hi):
        cur[i] = ext[i] + syn[i]
        syn[i] = 0.0


@njit(cache=True, inline="always")
def _spikes(
    v: np.ndarray,
    u: np.ndarray,
    c: np.ndarray,
    d: np.ndarray,
    peak: np.ndarray,
    n: int,
    offset: int,
    out: np.ndarray,
    ns: int,
) -> int:
    """Reset the ``n`` neurons at threshold ``peak`` (v <- c, u <- u + d) and record each one's index as neuron
    ``offset`` + i (the arrays are views from neuron ``offset``) in ``out`` from ``ns`` on; returns the new
    count."""
    for i in range(n):
        if v[i] >= peak[i]:
            v[i] = c[i]
            u[i] += d[i]
            out[ns] = offset + i
            ns += 1
    return ns


@njit(cache=True, inline="always")
def _snap_to_rest(
    v: np.ndarray, u: np.ndarray, ext: np.ndarray, rest_v: np.ndarray, rest_u: np.ndarray, snap: float
) -> None:
    """Set each input that :func:`_snaps` to its resting state (after the reset, as :func:`_run_active` and the
    Brian2 backend do)."""
    for i in range(v.shape[0]):
        on = _snaps(v[i], u[i], ext[i], rest_v[i], rest_u[i], snap)
        v[i] = rest_v[i] if on else v[i]
        u[i] = rest_u[i] if on else u[i]


@njit(cache=True, inline="always")
def _snaps(v: float, u: float, ext: float, rest_v: float, rest_u: float, snap: float) -> bool:
    """The rest snap's rule, one definition for both paths: an input (state v, u, current ext) has no current and
    its v and u are both within ``snap`` of its resting state (rest_v, rest_u). Scalars only, evaluated in full
    (``&``): an array argument costs a reference count at every call, and a short-circuit a branch the predictor
    misses; the two made the snap cost more than it saved (docs/engine.md)."""
    return (ext == 0.0) & (abs(v - rest_v) <= snap) & (abs(u - rest_u) <= snap)
