"""What every simulation backend shares: rasters, the spike monitor, and the Simulator interface.

A backend turns a :class:`~dmsnn.model.network.NetworkSpec` into something that runs; the
interface fixes the numerical scheme every backend must follow (module docstring of
:mod:`dmsnn.engine.numba_backend`), so that the same spec, weights and input sequence give
the same spikes on any backend (``dmsnn crosscheck`` measures how closely they agree).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from ..model.network import NetworkSpec
from ..model.weights import Weights


@dataclass
class Raster:
    """Spikes of one run: step index (since the run started) and global neuron index, in time order."""

    steps: np.ndarray
    neurons: np.ndarray

    def counts(self, n_neurons: int, from_step: int = 0) -> np.ndarray:
        """Spike count of every neuron at steps >= ``from_step``."""
        sel = self.steps >= from_step
        return np.bincount(self.neurons[sel], minlength=n_neurons)


class SpikeMonitor:
    """Records the spikes of every run and training iteration, like Brian2's ``SpikeMonitor``.

    Steps are absolute (counted since the simulator's last reset). Only spikes at steps
    before ``until_step`` are kept (None: all), which bounds the memory of a long training
    run whose first iterations are wanted (the firing figure).
    """

    def __init__(self, until_step: int | None = None) -> None:
        if until_step is not None and (isinstance(until_step, bool) or int(until_step) != until_step or until_step < 0):
            raise ValueError(f"until_step must be an integer >= 0 or None, got {until_step!r}")
        self.until_step = None if until_step is None else int(until_step)
        self._parts: list[Raster] = []

    def wants(self, start_step: int) -> bool:
        """Whether a run starting at absolute ``start_step`` has steps to record."""
        return self.until_step is None or start_step < self.until_step

    def add(self, raster: Raster, start_step: int) -> None:
        """Keep ``raster`` (steps relative to ``start_step``) up to ``until_step``."""
        steps = raster.steps + start_step
        keep = slice(None) if self.until_step is None else steps < self.until_step
        self._parts.append(Raster(steps[keep], raster.neurons[keep].copy()))

    def clear(self) -> None:
        self._parts.clear()

    @property
    def raster(self) -> Raster:
        """Every recorded spike (absolute steps), in time order."""
        if not self._parts:
            return Raster(np.empty(0, np.int64), np.empty(0, np.int64))
        return Raster(np.concatenate([p.steps for p in self._parts]), np.concatenate([p.neurons for p in self._parts]))

    @property
    def steps(self) -> np.ndarray:
        return self.raster.steps

    @property
    def neurons(self) -> np.ndarray:
        return self.raster.neurons


class PlasticityRule(NamedTuple):
    """The STDP rule's constants as the backends apply them (see :func:`dmsnn.engine.kernels.stdp_update`)."""

    table: np.ndarray  # the window sampled at the time step: entry k is Dt = (k - K) steps
    nearest: bool  # nearest-spike pairing (else all pairs)
    c_e: float
    c_i: float
    inh_sign: float  # +1: the inhibitory weight gets the same change, -1 the opposite
    budget: float  # per-output cap on sum |w| (0 = off)
    row_budget: float  # per-input cap on sum |w| (0 = off)

    @classmethod
    def of(cls, spec: NetworkSpec) -> PlasticityRule:
        syn = spec.synapses
        return cls(
            spec.stdp.table(spec.timing.dt_ms), spec.stdp.pairing == "nearest", syn.c_e, syn.c_i,
            1.0 if syn.inhibitory_update == "same" else -1.0, syn.incoming_budget or 0.0, syn.outgoing_budget or 0.0,
        )  # fmt: skip


def output_bundle_bounds(spec: NetworkSpec) -> tuple[np.ndarray, np.ndarray]:
    """For each output neuron, the first and one-past-last output index of its own bundle (its lateral targets)."""
    lo = np.empty(spec.n_outputs, dtype=np.int64)
    hi = np.empty(spec.n_outputs, dtype=np.int64)
    start = 0
    for b in spec.outputs:
        lo[start : start + b.size] = start
        hi[start : start + b.size] = start + b.size
        start += b.size
    return lo, hi


def resting_state(spec: NetworkSpec) -> tuple[np.ndarray, np.ndarray]:
    """(v, u) of every neuron at the resting state of its bundle's neuron model (mV, model units)."""
    bundles = spec.inputs + spec.outputs
    rest = np.array([b.neuron.resting_state for b in bundles])
    sizes = [b.size for b in bundles]
    return np.repeat(rest[:, 0], sizes).astype(float), np.repeat(rest[:, 1], sizes).astype(float)


def rest_snap(spec: NetworkSpec) -> tuple[float, np.ndarray]:
    """``network.drive.rest_snap_mv`` (0.0 when off) and the (2, n_inputs) resting (v, u) it sets inputs to.

    Every backend sets v to rest as v + (rest - v): with v within the snap of rest and rest 0 or at least twice
    the snap from 0, rest - v is exact (Sterbenz), so the sum is rest itself, bit for bit, as the Numba
    kernel's plain assignment. A resting state closer to 0 is refused."""
    snap = spec.drive.rest_snap_mv or 0.0
    v, u = resting_state(spec)
    rest = np.vstack([v[: spec.n_inputs], u[: spec.n_inputs]])
    bad = (rest != 0.0) & (np.abs(rest) < 2.0 * snap)
    if np.any(bad):
        worst = float(np.abs(rest[bad]).min())
        raise ValueError(
            f"network.drive.rest_snap_mv must be at most half the inputs' resting |v| and |u| (or they 0), "
            f"so that setting them to rest is exact; got {snap} with a resting value {worst}"
        )
    return snap, rest


class State(NamedTuple):
    """Neuron state: membrane potential v (mV), recovery u, and the synaptic pulses pending for the next step."""

    v: np.ndarray
    u: np.ndarray
    pending: np.ndarray


Pair = tuple[np.ndarray, np.ndarray]  # (exc, inh) weight arrays


class Simulator(ABC):
    """Runs a network: neuron state, plastic weights, and an optional :class:`SpikeMonitor`.

    Deterministic: the same spec, weights and input sequence give the same spikes.
    :attr:`weights` is a read-only view of the live weights; change them with :meth:`set_weights`.
    Subclasses (one module per backend) implement the ``_``-prefixed methods; this class
    checks every input once, for all of them.
    """

    backend: ClassVar[str]

    def __init__(self, spec: NetworkSpec, weights: Weights | None = None, monitor: SpikeMonitor | None = None) -> None:
        self.spec = spec
        self.monitor = monitor
        self.step_count = 0
        self.set_weights(weights if weights is not None else Weights.initial(spec))
        self.reset()

    def set_weights(self, weights: Weights) -> None:
        """Replace the plastic weights (copied)."""
        self._load_weights(*self._checked(weights, (self.spec.n_inputs, self.spec.n_outputs)))

    def set_weight_lines(self, rows: np.ndarray, row_weights: Weights, cols: np.ndarray, col_weights: Weights) -> None:
        """Replace the outgoing weights of the inputs ``rows`` by ``row_weights`` (len(rows), n_outputs), then the
        incoming weights of the outputs ``cols`` by ``col_weights`` (n_inputs, len(cols)), copied; the rest stay.
        One STDP iteration changes only the rows of inputs that spiked (and, under a per-output budget, the
        columns of outputs that spiked): syncing those is far cheaper than :meth:`set_weights` (online learning)."""
        rows, cols = self._indices("rows", rows, self.spec.n_inputs), self._indices("cols", cols, self.spec.n_outputs)
        row_w = self._checked(row_weights, (len(rows), self.spec.n_outputs))
        col_w = self._checked(col_weights, (self.spec.n_inputs, len(cols)))
        self._load_weight_lines(rows, row_w, cols, col_w)

    def copy_weight_lines(self, source: Simulator, rows: np.ndarray, cols: np.ndarray, scale: float = 1.0) -> None:
        """Set this network's weights on the input ``rows`` and output ``cols`` to ``scale`` x ``source``'s (a
        simulator of the same size): :meth:`set_weight_lines` with the source's lines, which a backend may do
        without the copies (online learning syncs its learner into the control network this way)."""
        shape = (self.spec.n_inputs, self.spec.n_outputs)
        if (source.spec.n_inputs, source.spec.n_outputs) != shape:
            raise ValueError(f"source must have {shape} weights, got {(source.spec.n_inputs, source.spec.n_outputs)}")
        if isinstance(scale, bool) or not isinstance(scale, float | int) or not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be a finite number > 0, got {scale!r}")
        rows, cols = self._indices("rows", rows, self.spec.n_inputs), self._indices("cols", cols, self.spec.n_outputs)
        self._copy_weight_lines(source, rows, cols, float(scale))

    def _copy_weight_lines(self, source: Simulator, rows: np.ndarray, cols: np.ndarray, scale: float) -> None:
        """Validated :meth:`copy_weight_lines`; a backend with a cheaper way than copying the lines overrides it."""
        w = source.weights
        row_w, col_w = Weights(w.exc[rows], w.inh[rows]), Weights(w.exc[:, cols], w.inh[:, cols])
        self.set_weight_lines(
            rows, Weights(scale * row_w.exc, scale * row_w.inh), cols, Weights(scale * col_w.exc, scale * col_w.inh)
        )

    def lines_changed_by(self, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The input rows and output columns of the weights that training iterations with these spike ``counts``
        ((k, n_neurons), what :meth:`train` returns) may have changed, for :meth:`set_weight_lines`.

        STDP changes only the outgoing weights of inputs that spiked (and the per-input budget rescales only
        those rows); the per-output budget, when on, rescales the incoming weights of outputs that spiked."""
        spiked = np.asarray(counts).reshape(-1, self.spec.n_neurons).any(axis=0)
        rows = np.flatnonzero(spiked[: self.spec.n_inputs])
        cols = np.flatnonzero(spiked[self.spec.n_inputs :]) if self.spec.synapses.incoming_budget else rows[:0]
        return rows, cols

    @staticmethod
    def _indices(name: str, idx: np.ndarray, n: int) -> np.ndarray:
        idx = np.asarray(idx, dtype=np.int64)
        if idx.ndim != 1 or (idx.size and not (0 <= idx.min() and idx.max() < n)):
            raise ValueError(f"{name} must be neuron indices in [0, {n}), got {idx!r}")
        return idx

    @staticmethod
    def _checked(weights: Weights, expected: tuple[int, int]) -> Pair:
        if weights.exc.shape != expected or weights.inh.shape != expected:
            raise ValueError(f"weights must have shape {expected}, got {weights.exc.shape} and {weights.inh.shape}")
        exc = np.array(weights.exc, dtype=float, order="C")
        inh = np.array(weights.inh, dtype=float, order="C")
        if not (np.all(np.isfinite(exc)) and np.all(np.isfinite(inh))):
            raise ValueError("weights contain NaN or inf")
        return exc, inh

    @property
    def weights(self) -> Weights:
        """Read-only view of the current weights (use ``.copy()`` to keep a snapshot)."""
        exc, inh = (a.view() for a in self._weight_arrays())
        exc.flags.writeable = False
        inh.flags.writeable = False
        return Weights(exc, inh)

    @property
    def state(self) -> State:
        """A copy of the neuron state (v, u, pending pulses), shape (n_neurons,) each."""
        return State(*(np.array(a, dtype=float) for a in self._state_arrays()))

    def set_state(self, v: np.ndarray, u: np.ndarray) -> None:
        """Set every neuron's (v, u) (mV, model units; shape (n_neurons,) each) and clear pending pulses."""
        shape = (self.spec.n_neurons,)
        v, u = np.array(v, dtype=float), np.array(u, dtype=float)
        if v.shape != shape or u.shape != shape:
            raise ValueError(f"v and u must have shape {shape}, got {v.shape} and {u.shape}")
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(u))):
            raise ValueError("v and u must be finite")
        self._reset_state(v, u)

    def compile(self) -> None:
        """Generate and compile the backend's code now (a zero-step run), so that timed runs exclude it."""
        self._run(np.zeros(self.spec.n_neurons), 0, learn=True)

    def reset(self) -> None:
        """Put every neuron at its resting state, clear pending synaptic currents, the clock and the monitor."""
        self._reset_state(*resting_state(self.spec))
        self.step_count = 0
        if self.monitor is not None:
            self.monitor.clear()

    def run(self, external: np.ndarray, n_steps: int, learn: bool = False) -> Raster:
        """Run ``n_steps`` with constant ``external`` current (shape (n_neurons,)).

        With ``learn`` the STDP rule is applied once, at the end, to all spike pairs of
        this run (pairs that straddle two runs are not counted).
        """
        ext = np.ascontiguousarray(external, dtype=float)
        if ext.shape != (self.spec.n_neurons,):
            raise ValueError(f"external current must have shape ({self.spec.n_neurons},), got {ext.shape}")
        self._check_steps(ext, n_steps)
        raster = self._run(ext, int(n_steps), learn)
        if self.monitor is not None and self.monitor.wants(self.step_count):
            self.monitor.add(raster, self.step_count)
        self.step_count += int(n_steps)
        return raster

    def run_sequence(self, external_rows: np.ndarray, n_steps: int, learn: bool = False) -> Raster:
        """Hold each row of ``external_rows`` (k, n_neurons) for ``n_steps`` in turn (a control-like input);
        returns all the spikes, steps counted from the start. Same result as ``run(row, n_steps, learn)`` per row."""
        ext = self._check_batch(external_rows, n_steps)
        n_steps = int(n_steps)
        parts = self._sequence(ext, n_steps, learn)
        steps = np.concatenate([r.steps + k * n_steps for k, r in enumerate(parts)] or [np.empty(0, np.int64)])
        neurons = np.concatenate([r.neurons for r in parts] or [np.empty(0, np.int64)])
        raster = Raster(steps, neurons)
        if self.monitor is not None and self.monitor.wants(self.step_count):
            self.monitor.add(raster, self.step_count)
        self.step_count += n_steps * len(ext)
        return raster

    def train(self, external_batch: np.ndarray, n_steps: int) -> np.ndarray:
        """One learning iteration of ``n_steps`` per row of ``external_batch`` (k, n_neurons).

        Same result as ``run(row, n_steps, learn=True)`` for each row, in one engine call;
        returns the spike counts (k, n_neurons). The monitor sees the iterations it wants.
        """
        ext = self._check_batch(external_batch, n_steps)
        n_steps = int(n_steps)
        if self.monitor is None:
            self.step_count += n_steps * len(ext)
            return self._train(ext, n_steps)
        counts = np.zeros(ext.shape, dtype=np.int64)
        k = 0
        while k < len(ext) and self.monitor.wants(self.step_count):
            counts[k] = self.run(ext[k], n_steps, learn=True).counts(self.spec.n_neurons)
            k += 1
        if k < len(ext):
            counts[k:] = self._train(ext[k:], n_steps)
            self.step_count += n_steps * (len(ext) - k)
        return counts

    def _check_batch(self, rows: np.ndarray, n_steps: int) -> np.ndarray:
        ext = np.ascontiguousarray(rows, dtype=float)
        if ext.ndim != 2 or ext.shape[1] != self.spec.n_neurons:
            raise ValueError(f"external currents must have shape (k, {self.spec.n_neurons}), got {ext.shape}")
        self._check_steps(ext, n_steps)
        return ext

    @staticmethod
    def _check_steps(ext: np.ndarray, n_steps: int) -> None:
        if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < 0:
            raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
        if not np.all(np.isfinite(ext)):
            raise ValueError("external current contains NaN or inf")

    @abstractmethod
    def _load_weights(self, exc: np.ndarray, inh: np.ndarray) -> None:
        """Take validated (n_inputs, n_outputs) float arrays as the live weights."""

    def _load_weight_lines(self, rows: np.ndarray, row_w: Pair, cols: np.ndarray, col_w: Pair) -> None:
        """Take validated rows, then columns, of the live weights; a backend with a cheaper way than reloading all
        overrides it."""
        exc, inh = (np.array(a, dtype=float) for a in self._weight_arrays())
        exc[rows], inh[rows] = row_w
        exc[:, cols], inh[:, cols] = col_w
        self._load_weights(exc, inh)

    @abstractmethod
    def _weight_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The live (exc, inh) arrays (or copies of them)."""

    @abstractmethod
    def _state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The live (v, u, pending) arrays."""

    @abstractmethod
    def _reset_state(self, v: np.ndarray, u: np.ndarray) -> None:
        """Set the neuron state to (v, u) and clear pending synaptic currents."""

    @abstractmethod
    def _run(self, ext: np.ndarray, n_steps: int, learn: bool) -> Raster:
        """Advance ``n_steps`` under constant ``ext``; with ``learn`` apply STDP to this run's raster."""

    @abstractmethod
    def _train(self, ext: np.ndarray, n_steps: int) -> np.ndarray:
        """One learning iteration per row of ``ext``; return the spike counts (k, n_neurons)."""

    def _sequence(self, ext: np.ndarray, n_steps: int, learn: bool) -> list[Raster]:
        """Each row for ``n_steps`` (relative steps per row); a backend with a cheaper way than one run per row
        overrides it."""
        return [self._run(row, n_steps, learn) for row in ext]
