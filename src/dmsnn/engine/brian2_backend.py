"""The reference backend: the same network built from Brian2's own objects (``pip install -e ".[reference]"``).

Two ``NeuronGroup`` objects hold the input and the output neurons; a ``run_regularly`` block
integrates each with NeMo's scheme (the module docstring of :mod:`dmsnn.engine.numba_backend`) in
its neuron model's statements (:mod:`dmsnn.model.neurons`), written one binary operation per
statement so that Brian2's code generation, which reorders sums and products, keeps the IEEE
order of the Numba kernel; ``threshold``/``reset`` fire and reset.
Two ``Synapses`` objects carry the one-step current pulses: the plastic input→output pairs
(weights ``w_e`` + ``w_i``) and the lateral inhibition inside each output bundle, run in that
order (the kernel's order of summation). A ``SpikeMonitor`` records every spike.

Plasticity: the rule pairs the spikes of a whole iteration (nearest pre spike on both sides
of each post spike, applied once at the end), which Brian2's event-driven synapse code
cannot express; the update runs as a custom step between iterations
(:func:`dmsnn.engine.stdp_numpy.stdp_step`, a NumPy implementation written independently of
the kernel), inside a ``network_operation`` when :meth:`Simulator.train` or
:meth:`Simulator.run_sequence` runs many iterations in one ``Network.run``.

``target``: Brian2's code generation target, ``"numpy"`` (no compiler) or ``"cython"``
(compiled; about a minute on a cold cache). For the cython target the C++ flags are set to
strict IEEE arithmetic (``-O3 -ffp-contract=off``, no ``-ffast-math``), as the comparison needs.
"""

from __future__ import annotations

import brian2 as b2
import numpy as np

from ..model.network import NetworkSpec
from ..model.neurons import NEURON_MODELS
from ..model.weights import Weights
from .base import PlasticityRule, Raster, Simulator, SpikeMonitor, output_bundle_bounds, rest_snap
from .options import Brian2Engine, checked
from .stdp_numpy import stdp_step

STRICT_GCC_FLAGS = ["-w", "-O3", "-ffp-contract=off", "-std=c++11"]

_STATE = """v : 1
u : 1
I_ext : 1
I_syn : 1
v_peak : 1 (constant)
h : 1 (shared, constant)
dt_step : 1 (shared, constant)
"""


def _population(spec: NetworkSpec, role: str, common: dict) -> tuple[b2.NeuronGroup, object]:
    """One ``NeuronGroup`` for the input (or output) neurons, integrated by a ``run_regularly`` block of their
    model's statements (:mod:`dmsnn.model.neurons`), and that block."""
    bundles = spec.inputs if role == "input" else spec.outputs
    model = NEURON_MODELS[spec.population_model(role)]  # one model per population, as in the Numba kernel
    names = [p.name for p in model.parameters]
    equations = _STATE + "".join(f"{name} : 1 (constant)\n" for name in names)
    if role == "input":
        equations += "rest_v : 1 (constant)\nrest_u : 1 (constant)\nrest_snap : 1 (shared, constant)\n"
    n = sum(b.size for b in bundles)
    g = b2.NeuronGroup(n, equations, threshold="v >= v_peak", reset=model.brian2_reset, **common)
    values = np.vstack([np.tile([[getattr(b.neuron, k) for k in names]], (b.size, 1)) for b in bundles])
    for k, name in enumerate(names):
        setattr(g, name, values[:, k])
    g.v_peak = np.repeat([b.neuron.spike_threshold for b in bundles], [b.size for b in bundles])
    g.h = spec.timing.dt_ms / spec.timing.substeps
    g.dt_step = spec.timing.dt_ms
    code = "cur = I_ext + I_syn\nI_syn = 0\n" + model.brian2_substep * spec.timing.substeps + model.brian2_u_step
    return g, g.run_regularly(code, when="groups", **common)


# network.drive.rest_snap_mv, after the reset (as the kernel): v + (rest - v) is rest exactly (engine.base.rest_snap)
_SNAP = """snap_dv = v - rest_v
snap_dv = abs(snap_dv)
snap_du = u - rest_u
snap_du = abs(snap_du)
snap_on = int(snap_dv <= rest_snap) * int(snap_du <= rest_snap) * int(I_ext == 0)
snap_dv = rest_v - v
snap_dv = snap_dv * snap_on
v = v + snap_dv
snap_du = rest_u - u
snap_du = snap_du * snap_on
u = u + snap_du
"""


def _rest_snap(spec: NetworkSpec, g: b2.NeuronGroup, common: dict) -> object | None:
    """The input group's rest snap (:func:`~dmsnn.engine.base.rest_snap`) as a block after the resets, or None
    when it is off."""
    snap, rest = rest_snap(spec)
    if snap <= 0.0:
        return None
    g.rest_v, g.rest_u, g.rest_snap = rest[0], rest[1], snap
    return g.run_regularly(_SNAP, when="after_resets", **common)


def _code_object_class(target: str) -> type:
    if checked(Brian2Engine, "target", target) == "numpy":
        from brian2.codegen.runtime.numpy_rt import NumpyCodeObject

        return NumpyCodeObject
    from brian2.codegen.runtime.cython_rt import CythonCodeObject

    b2.prefs.codegen.cpp.extra_compile_args_gcc = STRICT_GCC_FLAGS
    return CythonCodeObject


class Brian2Simulator(Simulator):
    """A :class:`~dmsnn.engine.Simulator` on Brian2 (one ``Network`` per simulator)."""

    backend = "brian2"

    def __init__(
        self,
        spec: NetworkSpec,
        weights: Weights | None = None,
        monitor: SpikeMonitor | None = None,
        target: str = "numpy",
    ) -> None:
        self.target = target
        self._build(spec, _code_object_class(target))
        self._rule = PlasticityRule.of(spec)
        super().__init__(spec, weights, monitor)

    def _build(self, spec: NetworkSpec, codeobj: type) -> None:
        self._dt = spec.timing.dt_ms * b2.ms
        common = {"dt": self._dt, "codeobj_class": codeobj}
        g_in, integrate_in = _population(spec, "input", common)
        g_out, integrate_out = _population(spec, "output", common)
        snap = _rest_snap(spec, g_in, common)
        plastic = b2.Synapses(g_in, g_out, "w_e : 1\nw_i : 1", on_pre="I_syn_post += w_e + w_i", **common)
        pre, post = np.meshgrid(np.arange(spec.n_inputs), np.arange(spec.n_outputs), indexing="ij")
        plastic.connect(i=pre.ravel(), j=post.ravel())  # synapse k = (k // n_out, k % n_out): weights row-major
        lat = spec.lateral_matrix()
        lo, hi = output_bundle_bounds(spec)  # the kernel's lateral targets: every pair inside a bundle
        src = np.repeat(np.arange(spec.n_outputs), hi - lo)
        dst = np.concatenate([np.arange(a, b) for a, b in zip(lo, hi)])
        lateral = b2.Synapses(g_out, g_out, "w_lat : 1 (constant)", on_pre="I_syn_post += w_lat", **common)
        lateral.connect(i=src, j=dst)
        lateral.w_lat = lat[src, dst]
        plastic.pre.order, lateral.pre.order = 0, 1  # the inputs' pulses are summed first, as in the kernel
        self._spikes = (b2.SpikeMonitor(g_in, codeobj_class=codeobj), b2.SpikeMonitor(g_out, codeobj_class=codeobj))
        self._groups, self._plastic = (g_in, g_out), plastic
        self._net = b2.Network(g_in, g_out, integrate_in, integrate_out, plastic, lateral, *self._spikes)
        if snap is not None:
            self._net.add(snap)
        self._seen = [0, 0]  # spikes of each monitor already handed out

    def _load_weights(self, exc: np.ndarray, inh: np.ndarray) -> None:
        self._plastic.w_e[:] = exc.ravel()
        self._plastic.w_i[:] = inh.ravel()

    def _weight_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        shape = (self.spec.n_inputs, self.spec.n_outputs)
        return np.array(self._plastic.w_e[:]).reshape(shape), np.array(self._plastic.w_i[:]).reshape(shape)

    def _state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        g_in, g_out = self._groups
        return tuple(np.concatenate([getattr(g_in, k)[:], getattr(g_out, k)[:]]) for k in ("v", "u", "I_syn"))

    def _reset_state(self, v: np.ndarray, u: np.ndarray) -> None:
        n_in = self.spec.n_inputs
        for g, part in zip(self._groups, (slice(0, n_in), slice(n_in, None))):
            g.v[:] = v[part]
            g.u[:] = u[part]
            g.I_syn[:] = 0.0

    def _new_spikes(self, start_step: int) -> Raster:
        """The spikes recorded since the last call, steps relative to ``start_step`` (absolute Brian2 step), in the
        kernel's order: by step, inputs before outputs, by index within each."""
        steps, neurons = [], []
        for k, (monitor, offset) in enumerate(zip(self._spikes, (0, self.spec.n_inputs))):
            steps.append(np.rint(np.asarray(monitor.t_[self._seen[k] :]) / float(self._dt)).astype(np.int64))
            neurons.append(np.asarray(monitor.i[self._seen[k] :], dtype=np.int64) + offset)
            self._seen[k] += len(neurons[-1])
        t, i = np.concatenate(steps), np.concatenate(neurons)
        order = np.lexsort((i, t))
        return Raster(t[order] - start_step, i[order])

    def _clock_step(self) -> int:
        return int(round(float(self._net.t) / float(self._dt)))

    def _learn(self, raster: Raster) -> None:
        exc, inh = self._weight_arrays()
        stdp_step(self._rule, self.spec.n_inputs, exc, inh, raster.steps, raster.neurons)
        self._load_weights(exc, inh)

    def _set_input(self, ext: np.ndarray) -> None:
        g_in, g_out = self._groups
        g_in.I_ext[:] = ext[: self.spec.n_inputs]
        g_out.I_ext[:] = ext[self.spec.n_inputs :]

    def _run(self, ext: np.ndarray, n_steps: int, learn: bool) -> Raster:
        start = self._clock_step()
        self._set_input(ext)
        self._net.run(n_steps * self._dt, namespace={})
        raster = self._new_spikes(start)
        if learn:
            self._learn(raster)
        return raster

    def _train(self, ext: np.ndarray, n_steps: int) -> np.ndarray:
        counts = [np.bincount(r.neurons, minlength=self.spec.n_neurons) for r in self._sequence(ext, n_steps, True)]
        return np.array(counts, dtype=np.int64).reshape(ext.shape)

    def _sequence(self, ext: np.ndarray, n_steps: int, learn: bool) -> list[Raster]:
        """All rows in one ``Network.run``: a network operation at each row's first step ends the previous row
        (its spikes, and STDP with ``learn``) and switches the input."""
        if len(ext) == 0 or n_steps == 0:
            return [self._run(row, n_steps, learn) for row in ext]
        start = self._clock_step()
        parts: list[Raster] = []

        def finish() -> None:
            parts.append(self._new_spikes(start + len(parts) * n_steps))
            if learn:
                self._learn(parts[-1])

        def boundary() -> None:
            step = self._clock_step() - start
            if step % n_steps:
                return
            if step:
                finish()
            self._set_input(ext[step // n_steps])

        op = b2.NetworkOperation(boundary, dt=self._dt, when="start")
        self._net.add(op)
        try:
            self._net.run(len(ext) * n_steps * self._dt, namespace={})
        finally:
            self._net.remove(op)
        finish()
        return parts
