"""The default backend: the Numba kernels of :mod:`dmsnn.engine.kernels` on arrays compiled from the spec.

Integration scheme (per time step ``dt``), the one every backend follows: the total current
I = external + synaptic pulses received from spikes of the previous step; v advances by
``substeps`` forward-Euler sub-steps of dt/substeps (stopping early once v reaches threshold, 30 mV for
the Izhikevich neuron), then u advances by one Euler step of dt, then a neuron at threshold spikes and is
reset (v <- c, u <- u + d; :mod:`dmsnn.model.neurons` for each model's update). This is NeMo's scheme
(the simulator the paper used). A spike of neuron i at step t adds W[i, j] to the current of neuron j at
step t + 1 only.
"""

from __future__ import annotations

import numba
import numpy as np

from ..model.network import NetworkSpec
from ..model.weights import Weights
from .base import Pair, PlasticityRule, Raster, Simulator, SpikeMonitor, output_bundle_bounds, rest_snap
from .kernels import KERNELS, Plasticity, Topology, copy_weight_lines, run_steps, stdp_update, train_batch
from .options import NumbaEngine, checked


def topology(spec: NetworkSpec) -> Topology:
    """The kernels' view of a spec's fixed structure: neuron parameters, lateral weights, bundle bounds, clock."""
    lo, hi = output_bundle_bounds(spec)
    params = np.ascontiguousarray(spec.neuron_params().T)
    lateral = np.ascontiguousarray(spec.lateral_matrix())
    dt, substeps = float(spec.timing.dt_ms), int(spec.timing.substeps)
    models = [KERNELS[spec.population_model(role)] for role in ("input", "output")]
    snap, rest = rest_snap(spec)
    return Topology(params, spec.n_inputs, lateral, lo, hi, dt, substeps, True, *models, snap, rest)


class NumbaSimulator(Simulator):
    """Compiled and event-driven: only the weight rows of neurons that spiked are touched, and only the inputs not
    yet settled are integrated; on ``threads`` threads.

    ``skip_settled`` (``[engine.numba]``): skip an input whose last step left its state bit-identical until its
    current changes, and run the input layer, then the output layer (exact: the same spikes and weights as the
    dense loop, :func:`~.kernels.run_steps`); False integrates every neuron at every step (the dense loop, for
    comparison: ``dmsnn bench``). ``threads``: the input layer, the output layer's groups of bundles and the STDP
    update run in this many parts, each on a thread of Numba's pool (at most ``numba.config.NUMBA_NUM_THREADS``
    at once). The parts do the same operations on every neuron and synapse, so the results are the same bits
    whatever the count; 1 starts no thread.
    """

    backend = "numba"

    def __init__(
        self,
        spec: NetworkSpec,
        weights: Weights | None = None,
        monitor: SpikeMonitor | None = None,
        skip_settled: bool = True,
        threads: int = 1,
    ) -> None:
        skip_settled = checked(NumbaEngine, "skip_settled", skip_settled)
        threads = checked(NumbaEngine, "threads", threads)
        self._topology = topology(spec)._replace(skip_settled=skip_settled)
        self._threads = threads if threads > 1 else None  # the kernels' parts (None: one, no thread started)
        self._pool = min(threads, self.max_threads())  # threads to wake for a parallel part
        self._rule = PlasticityRule.of(spec)
        self._capacity = 0
        self._spk_t = self._spk_i = self._scratch = np.empty(0, dtype=np.int64)
        self._work = np.zeros(spec.n_neurons, dtype=np.int64)  # STDP's raster grouping: all 0 between calls
        super().__init__(spec, weights, monitor)

    @staticmethod
    def max_threads() -> int:
        """The threads Numba's pool holds (by default one per core): more parts than this take turns."""
        return int(numba.config.NUMBA_NUM_THREADS)

    def _load_weights(self, exc: np.ndarray, inh: np.ndarray) -> None:
        self._exc, self._inh = exc, inh
        self._net = exc + inh
        self._colsum = (exc - inh).sum(axis=0)

    def _load_weight_lines(self, rows: np.ndarray, row_w: Pair, cols: np.ndarray, col_w: Pair) -> None:
        (exc_r, inh_r), (exc_c, inh_c) = row_w, col_w
        before = (self._exc[rows] - self._inh[rows]).sum(axis=0)
        self._exc[rows], self._inh[rows] = exc_r, inh_r
        self._net[rows] = exc_r + inh_r
        self._colsum += (exc_r - inh_r).sum(axis=0) - before
        self._exc[:, cols], self._inh[:, cols] = exc_c, inh_c
        self._net[:, cols] = exc_c + inh_c
        self._colsum[cols] = (exc_c - inh_c).sum(axis=0)

    def _copy_weight_lines(self, source: Simulator, rows: np.ndarray, cols: np.ndarray, scale: float) -> None:
        if not isinstance(source, NumbaSimulator):
            super()._copy_weight_lines(source, rows, cols, scale)
            return
        copy_weight_lines(self._plasticity(), source._exc, source._inh, rows, cols, scale)

    def _weight_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return self._exc, self._inh

    def _state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.v, self.u, self.syn

    def _reset_state(self, v: np.ndarray, u: np.ndarray) -> None:
        self.v, self.u = v, u
        self.syn = np.zeros(self.spec.n_neurons)
        self._settled_at = np.full(self.spec.n_inputs, np.nan)  # no input is known to be settled (kernels)

    def _buffers(self, n_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The kernels' raster buffers and the scratch for their parts' spikes, for runs of ``n_steps`` steps."""
        need = n_steps * self.spec.n_neurons
        if need > self._capacity:
            self._spk_t = np.empty(need, dtype=np.int64)
            self._spk_i = np.empty(need, dtype=np.int64)
            self._scratch = np.empty(need, dtype=np.int64)
            self._capacity = need
        return self._spk_t, self._spk_i, self._scratch

    def _plasticity(self) -> Plasticity:
        """The live weight arrays (updated in place by the kernels) and the rule's constants."""
        return Plasticity(self._exc, self._inh, self._net, self._colsum, self._rule)

    def compile(self) -> None:
        super().compile()
        self._train(np.zeros((0, self.spec.n_neurons)), 0)

    def _size_pool(self) -> None:
        """Wake no more of Numba's threads than there are parts (its pool has one per core by default)."""
        if self._pool > 1 and numba.get_num_threads() != self._pool:
            numba.set_num_threads(self._pool)

    def _train(self, ext: np.ndarray, n_steps: int) -> np.ndarray:
        counts = np.zeros(ext.shape, dtype=np.int64)
        plast, state = self._plasticity(), (self.v, self.u, self.syn)
        buffers = self._buffers(n_steps)
        self._size_pool()
        args = (counts, self._settled_at, *buffers, self._work, self._threads)
        train_batch(self._topology, plast, *state, ext, n_steps, *args)
        return counts

    def _run(self, ext: np.ndarray, n_steps: int, learn: bool) -> Raster:
        spk_t, spk_i, scratch = self._buffers(n_steps)
        self._size_pool()
        ns = run_steps(
            self._topology,
            self.v,
            self.u,
            self.syn,
            ext,
            n_steps,
            self._net,
            spk_t,
            spk_i,
            self._settled_at,
            scratch,
            self._threads,
        )
        if learn:
            stdp_update(self._topology, self._plasticity(), spk_t, spk_i, ns, self._work, self._threads)
        return Raster(spk_t[:ns].copy(), spk_i[:ns].copy())
