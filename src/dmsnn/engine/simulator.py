"""Simulator: compiles a :class:`~dmsnn.model.network.NetworkSpec` into arrays and runs it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.network import NetworkSpec
from .kernels import Plasticity, Topology, run_steps, stdp_update, train_batch


@dataclass
class Weights:
    """Plastic input→output weights, shape (n_inputs, n_outputs) each (model current units)."""

    exc: np.ndarray
    inh: np.ndarray

    @classmethod
    def initial(cls, spec: NetworkSpec) -> Weights:
        shape = (spec.n_inputs, spec.n_outputs)
        return cls(np.full(shape, spec.synapses.initial_e), np.full(shape, spec.synapses.initial_i))

    def copy(self) -> Weights:
        return Weights(self.exc.copy(), self.inh.copy())

    @property
    def net(self) -> np.ndarray:
        """Summed excitatory + inhibitory weight of each pair."""
        return self.exc + self.inh


@dataclass
class Raster:
    """Spikes of one run: step index (since the run started) and global neuron index."""

    steps: np.ndarray
    neurons: np.ndarray

    def counts(self, n_neurons: int, from_step: int = 0) -> np.ndarray:
        """Spike count of every neuron at steps >= ``from_step``."""
        sel = self.steps >= from_step
        return np.bincount(self.neurons[sel], minlength=n_neurons)


def topology(spec: NetworkSpec) -> Topology:
    """The kernels' view of a spec's fixed structure: neuron parameters, lateral weights, bundle bounds, clock."""
    lo = np.empty(spec.n_outputs, dtype=np.int64)
    hi = np.empty(spec.n_outputs, dtype=np.int64)
    start = 0
    for b in spec.outputs:
        lo[start : start + b.size] = start
        hi[start : start + b.size] = start + b.size
        start += b.size
    params = np.ascontiguousarray(spec.neuron_params().T)
    lateral = np.ascontiguousarray(spec.lateral_matrix())
    return Topology(params, spec.n_inputs, lateral, lo, hi, float(spec.timing.dt_ms), int(spec.timing.substeps))


class Simulator:
    """Runs a network: neuron state, weights, and optional spike recording.

    Deterministic: the same spec, weights and input sequence give bit-identical spikes.
    ``record=True`` keeps every raster (with absolute step offsets) in :attr:`recorded`.
    :attr:`weights` is a read-only view of the live weights; change them with
    :meth:`set_weights` (which also rebuilds the derived net weights and column sums).
    """

    def __init__(self, spec: NetworkSpec, weights: Weights | None = None, record: bool = False) -> None:
        self.spec = spec
        self.set_weights(weights if weights is not None else Weights.initial(spec))
        self._topology = topology(spec)
        self._table = spec.stdp.table(spec.timing.dt_ms)
        self._capacity = 0
        self.record = record
        self.recorded: list[Raster] = []
        self.reset()

    def set_weights(self, weights: Weights) -> None:
        """Replace the plastic weights (copied)."""
        expected = (self.spec.n_inputs, self.spec.n_outputs)
        if weights.exc.shape != expected or weights.inh.shape != expected:
            raise ValueError(f"weights must have shape {expected}, got {weights.exc.shape} and {weights.inh.shape}")
        self._exc = np.array(weights.exc, dtype=float, order="C")
        self._inh = np.array(weights.inh, dtype=float, order="C")
        self._net = self._exc + self._inh
        self._colsum = (self._exc - self._inh).sum(axis=0)

    @property
    def weights(self) -> Weights:
        """Read-only view of the current weights (use ``.copy()`` to keep a snapshot)."""
        exc, inh = self._exc.view(), self._inh.view()
        exc.flags.writeable = False
        inh.flags.writeable = False
        return Weights(exc, inh)

    def reset(self) -> None:
        """Put every neuron at its resting state, clear pending synaptic currents and the clock."""
        rest = np.array([b.neuron.resting_state for b in self.spec.inputs + self.spec.outputs])
        sizes = [b.size for b in self.spec.inputs + self.spec.outputs]
        self.v = np.repeat(rest[:, 0], sizes).astype(float)
        self.u = np.repeat(rest[:, 1], sizes).astype(float)
        self.syn = np.zeros(self.spec.n_neurons)
        self.step_count = 0
        self.recorded.clear()

    def _buffers(self, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        need = n_steps * self.spec.n_neurons
        if need > self._capacity:
            self._spk_t = np.empty(need, dtype=np.int64)
            self._spk_i = np.empty(need, dtype=np.int64)
            self._capacity = need
        return self._spk_t, self._spk_i

    def _plasticity(self) -> Plasticity:
        """The live weight arrays (updated in place by the kernels) and the rule's constants."""
        syn = self.spec.synapses
        return Plasticity(
            self._exc, self._inh, self._net, self._colsum, self._table, self.spec.stdp.pairing == "nearest",
            syn.c_e, syn.c_i, 1.0 if syn.inhibitory_update == "same" else -1.0, syn.incoming_budget or 0.0,
            syn.outgoing_budget or 0.0,
        )  # fmt: skip

    def train(self, external_batch: np.ndarray, n_steps: int) -> np.ndarray:
        """One learning iteration of ``n_steps`` per row of ``external_batch`` (k, n_neurons), compiled end to end.

        Same result as calling ``run(row, n_steps, learn=True)`` for each row; returns the
        spike counts (k, n_neurons). Spikes are not recorded.
        """
        ext = np.ascontiguousarray(external_batch, dtype=float)
        if ext.ndim != 2 or ext.shape[1] != self.spec.n_neurons:
            raise ValueError(f"external_batch must have shape (k, {self.spec.n_neurons}), got {ext.shape}")
        if not np.all(np.isfinite(ext)):
            raise ValueError("external current contains NaN or inf")
        counts = np.zeros(ext.shape, dtype=np.int64)
        train_batch(self._topology, self._plasticity(), self.v, self.u, self.syn, ext, n_steps, counts)
        self.step_count += n_steps * ext.shape[0]
        return counts

    def run(self, external: np.ndarray, n_steps: int, learn: bool = False) -> Raster:
        """Run ``n_steps`` with constant ``external`` current (shape (n_neurons,)).

        With ``learn`` the STDP rule is applied once, at the end, to all spike pairs of
        this run (pairs that straddle two runs are not counted).
        """
        ext = np.ascontiguousarray(external, dtype=float)
        if ext.shape != (self.spec.n_neurons,):
            raise ValueError(f"external current must have shape ({self.spec.n_neurons},), got {ext.shape}")
        if not np.all(np.isfinite(ext)):
            raise ValueError("external current contains NaN or inf")
        spk_t, spk_i = self._buffers(n_steps)
        ns = run_steps(self._topology, self.v, self.u, self.syn, ext, n_steps, self._net, spk_t, spk_i)
        if learn:
            stdp_update(self._topology, self._plasticity(), spk_t, spk_i, ns)
        raster = Raster(spk_t[:ns].copy(), spk_i[:ns].copy())
        if self.record:
            self.recorded.append(Raster(raster.steps + self.step_count, raster.neurons))
        self.step_count += n_steps
        return raster
