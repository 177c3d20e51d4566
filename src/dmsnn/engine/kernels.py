"""Numba kernels of the default backend: neuron integration with event-driven synapses, STDP from a raster.

Integration scheme (per time step ``dt``): the total current I = external + synaptic
pulses received from spikes of the previous step; v advances by ``substeps`` forward-Euler
sub-steps of dt/substeps (stopping early once v reaches threshold), then u advances by one Euler
step of dt, then a neuron at threshold spikes and is reset (v <- c, u <- u + d). This
is NeMo's scheme (the simulator the paper used) with 4 sub-steps of 0.25 ms.

Neuron models (:mod:`dmsnn.model.neurons`): each has its v sub-step and u step here, picked per population by
its code in :data:`KERNELS`; the threshold and reset are shared (per-neuron threshold, v <- p2, u <- u + p3).
A new model adds its two loops to :func:`_v_substep` and :func:`_u_step` and its name to :data:`KERNELS`.

Synapse model: a spike of neuron i at step t adds W[i, j] to the current of neuron j at
step t + 1 only (a one-step current pulse). Only rows of neurons that spiked are touched.

Parts and threads: the settled path runs the input layer, then the output layer, and both it and the STDP update
can split their work into ``threads`` parts (:func:`_run_active`, :func:`stdp_update`), each run by a thread of
Numba's pool from a ``parallel=True`` wrapper (``_run_*``). A part owns whole neurons, columns or presynaptic
inputs and does their operations in the order one loop would, so the results are the same bits whatever the
count. ``threads=None`` runs each stage directly, as one part: the compiler then drops the branches that start
threads (it prunes tests of an argument against None), so the parallel wrappers, slow to compile, are compiled
only for a simulator that uses them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..model.neurons import SPIKE_THRESHOLD_MV
from .base import PlasticityRule

IZHIKEVICH = 0  # dv/dt = 0.04 v^2 + 5 v + 140 - u + I; du/dt = a (b v - u); rows a, b, c, d
LIF = 1  # dv/dt = (v_rest - v) / tau_m + I, held while u (refractory ms left) > 0; rows tau_m, v_rest, v_reset, t_ref
KERNELS = {"izhikevich": IZHIKEVICH, "lif": LIF}  # neuron model name -> kernel code
IZHIKEVICH_PEAK = SPIKE_THRESHOLD_MV  # a compile-time constant of the Izhikevich loop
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
    in_model: int = IZHIKEVICH  # kernel code (:data:`KERNELS`) of the input neurons
    out_model: int = IZHIKEVICH  # and of the output neurons
    rest_snap: float = 0.0  # mV: an input with no current this near rest in v and u is set to it (0: off)
    rest: np.ndarray = np.zeros((2, 0))  # (2, n_in): each input's resting (v, u), the snap's target


class Plasticity(NamedTuple):
    """The plastic weights (updated in place), kept-in-step derived arrays, and the STDP rule's constants."""

    w_exc: np.ndarray  # (n_in, n_out) in [0, c_e]
    w_inh: np.ndarray  # (n_in, n_out) in [c_i, 0]
    w_net: np.ndarray  # w_exc + w_inh
    colsum: np.ndarray  # (n_out,) column sums of |w_exc| + |w_inh|
    rule: PlasticityRule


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
    parts, one per thread (None: one, and no thread started; see the module docstring).
    """
    if not net.skip_settled:
        return _run_dense(net, v, u, syn, ext, n_steps, w_net, spk_t, spk_i)
    if net.in_model == IZHIKEVICH and net.out_model == IZHIKEVICH:  # the models as constants: the compiler drops
        # the other models' branches of the inlined loops (a quarter faster on small networks)
        return _run_active(
            IZHIKEVICH, IZHIKEVICH, net, v, u, syn, ext, n_steps, w_net, spk_t, spk_i, settled_at, scratch, threads
        )
    return _run_active(
        net.in_model, net.out_model, net, v, u, syn, ext, n_steps, w_net, spk_t, spk_i, settled_at, scratch, threads
    )


@njit(cache=True, inline="always")
def _run_active(
    mi: int,
    mo: int,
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
    """:func:`run_steps` integrating only the inputs that are not settled (``mi``/``mo``: the kernel codes of the
    inputs' and the outputs' neuron model), one layer after the other, each in ``threads`` parts (None: one).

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
    chunks = _even_parts(k, _parts(threads))  # input chunk c: packed inputs chunks[c] .. chunks[c + 1] - 1
    in_counts = np.zeros((chunks.shape[0] - 1, n_steps + 1), dtype=np.int64)  # chunk c's spikes before step t
    in_spk = scratch[: k * n_steps]  # chunk c's spikes from chunks[c] * n_steps on
    packed = (idx, v[idx], u[idx], ext[idx], pa[idx], pb[idx], pk[idx])  # their state, current and parameters
    if threads is None:
        _input_chunk(mi, net, packed, (v, u, settled_at), n_steps, in_spk, in_counts[0])
    else:
        _run_inputs(mi, net, packed, (v, u, settled_at), n_steps, chunks, in_spk, in_counts)
    groups = _bundle_groups(net.out_lo, n - n_in, _parts(threads))  # output group g: outputs groups[g] .. [g + 1] - 1
    out_counts = np.zeros((groups.shape[0] - 1, n_steps + 1), dtype=np.int64)
    out_spk = scratch[n_in * n_steps : n * n_steps]  # group g's spikes from groups[g] * n_steps on
    state, inputs = (v, u, syn, ext), (in_spk, chunks, in_counts)
    if threads is None:
        _output_group(mo, net, state, n_steps, w_net, inputs, 0, n - n_in, out_spk, out_counts[0])
    else:
        _run_outputs(mo, net, state, n_steps, w_net, inputs, groups, out_spk, out_counts)
    ns = 0
    for t in range(n_steps):
        ns = _merge_step(t, in_spk, chunks, in_counts, spk_t, spk_i, ns)
        ns = _merge_step(t, out_spk, groups, out_counts, spk_t, spk_i, ns)
    return ns


@njit(cache=True, inline="always")
def _merge_step(
    t: int, parts_spk: np.ndarray, bounds: np.ndarray, counts: np.ndarray, spk_t: np.ndarray, spk_i: np.ndarray, ns: int
) -> int:
    """Append step ``t``'s spikes of each part (``bounds``, ``counts``: as :func:`_run_active` keeps them) to the
    raster, parts in order; returns the new count."""
    n_steps = counts.shape[1] - 1
    for c in range(counts.shape[0]):
        at = bounds[c] * n_steps
        for s in range(counts[c, t], counts[c, t + 1]):
            spk_t[ns] = t
            spk_i[ns] = parts_spk[at + s]
            ns += 1
    return ns


@njit(cache=True, inline="always")
def _parts(threads: int | None) -> int:
    """How many parts a stage runs in: ``threads``, or 1 for None."""
    if threads is None:
        return 1
    return threads


@njit(cache=True)
def _even_parts(n: int, parts: int) -> np.ndarray:
    """Bounds of ``min(parts, n)`` (at least 1) contiguous parts of ``range(n)``, as even as they can be."""
    p = max(min(parts, n), 1)
    bounds = np.empty(p + 1, dtype=np.int64)
    for c in range(p + 1):
        bounds[c] = c * n // p
    return bounds


@njit(cache=True)
def _bundle_groups(out_lo: np.ndarray, n_out: int, parts: int) -> np.ndarray:
    """Bounds of at most ``parts`` contiguous groups of whole output bundles (``out_lo``: :class:`Topology`), each
    cut at the first bundle start at or after an even share of the outputs."""
    bounds = np.empty(max(parts, 1) + 1, dtype=np.int64)
    bounds[0] = 0
    g = 1
    for j in range(1, n_out):
        if g < parts and out_lo[j] == j and j * parts >= g * n_out:  # j starts a bundle past share g
            bounds[g] = j
            g += 1
    bounds[g] = n_out
    return bounds[: g + 1]


@njit(cache=True, parallel=True)
def _run_inputs(
    mi: int,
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
        _input_chunk(mi, net, part, home, n_steps, in_spk[lo * n_steps : hi * n_steps], counts[c])


@njit(cache=True, parallel=True)
def _run_outputs(
    mo: int,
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
        _output_group(mo, net, state, n_steps, w_net, inputs, lo, hi, out_spk[lo * n_steps :], counts[g])


@njit(cache=True, inline="always")
def _output_group(
    mo: int,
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
            _v_substep(mo, vo, uo, cur, ao, bo, ko, h, 0, m)
        _u_step(mo, uo, vo, ao, bo, dt, 0, m)
        first = ns
        ns = _spikes(vo, uo, co, do, ko, m, a, out, ns)
        for c in range(in_counts.shape[0]):  # the pulses of this step's spikes, inputs first, in raster order
            at = chunks[c] * n_steps
            for s in range(in_counts[c, t], in_counts[c, t + 1]):
                _row_pulses(so, w_net, in_spk[at + s], lo, m)
        for f in range(first, ns):
            _lateral_pulses(so, net.lateral, net.out_lo, net.out_hi, out[f] - n_in, lo)
    counts[n_steps] = ns


@njit(cache=True, inline="always")
def _input_chunk(
    mi: int,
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
            _v_substep(mi, vm, um, em, am, bm, km, h, 0, k)
        _u_step(mi, um, vm, am, bm, dt, 0, k)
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
    mi, mo = net.in_model, net.out_model
    cur = np.empty(n)
    n_out = n - n_in  # the outputs, as views from the first (for the loops of a second model, and the pulses)
    vo, uo, co, so, ao, bo, ko = v[n_in:], u[n_in:], cur[n_in:], syn[n_in:], pa[n_in:], pb[n_in:], pk[n_in:]
    ns = 0
    for t in range(n_steps):
        _step_currents(cur, ext, syn, 0, n)  # an input's pending pulse is always 0: no synapse reaches it
        if mi == mo:  # one loop over all neurons: two short loops cost twice as much (dmsnn bench)
            for _ in range(substeps):
                _v_substep(mi, v, u, cur, pa, pb, pk, h, 0, n)
            _u_step(mi, u, v, pa, pb, dt, 0, n)
        else:
            for _ in range(substeps):
                _v_substep(mi, v, u, cur, pa, pb, pk, h, 0, n_in)
                _v_substep(mo, vo, uo, co, ao, bo, ko, h, 0, n_out)
            _u_step(mi, u, v, pa, pb, dt, 0, n_in)
            _u_step(mo, uo, vo, ao, bo, dt, 0, n_out)
        first = ns
        ns = _spikes(v, u, params[2], params[3], pk, n, 0, spk_i, ns)
        spk_t[first:ns] = t
        if net.rest_snap > 0.0:
            _snap_to_rest(v[:n_in], u[:n_in], ext[:n_in], net.rest[0], net.rest[1], net.rest_snap)
        _propagate(so, w_net, net.lateral, net.out_lo, net.out_hi, n_in, spk_i, first, ns)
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
def _v_substep(
    model: int,
    v: np.ndarray,
    u: np.ndarray,
    cur: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    peak: np.ndarray,
    h: float,
    lo: int,
    hi: int,
) -> None:
    """One forward-Euler sub-step of v; a neuron that reached threshold stops integrating (NeMo). The order of
    operations is the one the model's Brian2 statements spell out."""
    if model == LIF:
        for i in range(lo, hi):
            vi = v[i]
            nv = vi + h * ((p1[i] - vi) / p0[i] + cur[i])
            v[i] = nv if vi < peak[i] and u[i] <= 0.0 else vi
    else:  # the Izhikevich threshold is fixed: a constant keeps this loop as fast as it was before models
        for i in range(lo, hi):
            vi = v[i]
            nv = vi + h * ((0.04 * vi + 5.0) * vi + 140.0 - u[i] + cur[i])
            v[i] = nv if vi < IZHIKEVICH_PEAK else vi


@njit(cache=True, inline="always")
def _u_step(
    model: int, u: np.ndarray, v: np.ndarray, p0: np.ndarray, p1: np.ndarray, dt: float, lo: int, hi: int
) -> None:
    """One Euler step of u with the new v (LIF: the refractory time left falls by dt, not below 0)."""
    if model == LIF:
        for i in range(lo, hi):
            w = u[i] - dt
            u[i] = w * (1.0 if w > 0.0 else 0.0)
    else:
        for i in range(lo, hi):
            u[i] += dt * p0[i] * (p1[i] * v[i] - u[i])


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


@njit(cache=True, inline="always")  # called every step: a real call would cost more than its loop
def _propagate(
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
            _row_pulses(pulses, w_net, i, 0, n_out)
        else:
            _lateral_pulses(pulses, lateral, out_lo, out_hi, i - n_in, 0)


@njit(cache=True, inline="always")
def _row_pulses(pulses: np.ndarray, w_net: np.ndarray, i: int, lo: int, m: int) -> None:
    """Input ``i``'s pulses to the ``m`` outputs from output ``lo`` on (``pulses``: a view from output ``lo``)."""
    row = w_net[i, lo : lo + m]
    for j in range(m):
        pulses[j] += row[j]


@njit(cache=True, inline="always")
def _lateral_pulses(
    pulses: np.ndarray, lateral: np.ndarray, out_lo: np.ndarray, out_hi: np.ndarray, o: int, lo: int
) -> None:
    """Output ``o``'s lateral pulses inside its bundle (``pulses``: a view from output ``lo``, which holds the
    bundle)."""
    for j in range(out_lo[o], out_hi[o]):
        pulses[j - lo] += lateral[o, j]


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

    ``plast`` (:class:`Plasticity`) holds the weights and the rule. ``table[k]`` is the weight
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
    runs in ``threads`` parts of those, or in one for None (:func:`_post_updates`, :func:`_scale_rows`,
    :func:`_nearest_gains`), each column's numbers computed in the same order whatever the parts.
    """
    n_in, n_out = net.n_in, plast.w_exc.shape[1]
    table, nearest, _, _, _, _, row_budget = plast.rule
    neurons, lo, hi, times = _by_neuron(spk_t, spk_i, ns, work)
    npre = np.searchsorted(neurons, n_in)  # the spiking inputs come first, in index order, then the outputs
    grouped = (neurons, lo, hi, times, npre)
    gain = _nearest_gains(table, nearest, grouped, spk_t, spk_i, ns, n_in, threads)
    weights = (plast.w_exc, plast.w_inh, plast.w_net, plast.colsum)  # flat: a parallel region takes no nesting
    posts = npre + _even_parts(neurons.shape[0] - npre, _parts(threads))  # the spiking outputs, in parts
    if threads is None:
        changed = _post_updates(n_in, weights, plast.rule, grouped, gain, posts[0], posts[1])
    else:
        changed = _run_post_updates(n_in, weights, plast.rule, grouped, gain, posts)
    if row_budget > 0.0:
        pre = neurons[:npre]
        totals = _row_totals(plast.w_exc, plast.w_inh, pre)
        over = totals > row_budget
        rows, scales = pre[over], row_budget / totals[over]
        if threads is None:
            _scale_rows(weights, rows, scales, 0, n_out)
        else:
            _run_scale_rows(weights, rows, scales, _even_parts(n_out, threads))
    return changed


@njit(cache=True, parallel=True)
def _run_post_updates(
    n_in: int,
    weights: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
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
    weights: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    rule: PlasticityRule,
    grouped: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int],
    gain: np.ndarray,
    first: int,
    last: int,
) -> int:
    """The pair changes, clipping and column budget (:func:`stdp_update`) of the spiking outputs
    ``neurons[first:last]`` (``weights``: :class:`Plasticity`'s four arrays; ``grouped``: :func:`_by_neuron`'s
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
        if budget > 0.0 and colsum[jo] > budget:
            total = 0.0  # exact sum before rescaling, so rounding in colsum never accumulates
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
    return changed


@njit(cache=True, parallel=True)
def _run_scale_rows(
    weights: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    rows: np.ndarray,
    scales: np.ndarray,
    cols: np.ndarray,
) -> None:
    """:func:`_scale_rows` on each part ``cols[p]:cols[p + 1]`` of the output columns, one per thread."""
    for p in prange(cols.shape[0] - 1):
        _scale_rows(weights, rows, scales, cols[p], cols[p + 1])


@njit(cache=True, inline="always")
def _scale_rows(
    weights: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    rows: np.ndarray,
    scales: np.ndarray,
    lo: int,
    hi: int,
) -> None:
    """The row budget's rescaling (:func:`stdp_update`): input ``rows[r]``'s weights to outputs ``lo .. hi - 1``
    times ``scales[r]``, rows in order, keeping ``w_net`` and ``colsum`` in step (``weights``: as
    :func:`_post_updates`)."""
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
        _run_gain_rows(table, grouped, post_at, gain, _even_parts(npre, threads))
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
