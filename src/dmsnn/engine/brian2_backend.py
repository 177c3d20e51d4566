"""The reference backend: the same network built from Brian2's own objects (``pip install -e ".[reference]"``).

One ``NeuronGroup`` holds every neuron (inputs first); a ``run_regularly`` block integrates
NeMo's scheme (the module docstring of :mod:`dmsnn.engine.numba_backend`), written one
binary operation per statement so that Brian2's code generation, which reorders sums and
products, keeps the IEEE order of the Numba kernel; ``threshold``/``reset`` fire and reset.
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
from ..model.neuron import SPIKE_THRESHOLD_MV
from .base import PlasticityRule, Raster, Simulator, SpikeMonitor, Weights, output_bundle_bounds
from .stdp_numpy import stdp_step

TARGETS = ("numpy", "cython")
STRICT_GCC_FLAGS = ["-w", "-O3", "-ffp-contract=off", "-std=c++11"]

_SUBSTEP = """k1 = 0.04 * v
k2 = k1 + 5.0
k3 = k2 * v
k4 = k3 + 140.0
k5 = k4 - u
k6 = k5 + cur
k7 = h * k6
k8 = v + k7
v = k8 * int(v < {th}) + v * int(v >= {th})
"""
_RECOVERY = """m1 = b * v
m2 = m1 - u
m3 = dt_step * a
m4 = m3 * m2
u = u + m4
"""
_MODEL = """v : 1
u : 1
I_ext : 1
I_syn : 1
a : 1 (constant)
b : 1 (constant)
c : 1 (constant)
d : 1 (constant)
h : 1 (shared, constant)
dt_step : 1 (shared, constant)
"""


def _code_object_class(target: str) -> type:
    if target not in TARGETS:
        raise ValueError(f"brian2 target must be one of {list(TARGETS)}, got {target!r}")
    if target == "numpy":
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
        n, n_in = spec.n_neurons, spec.n_inputs
        self._dt = spec.timing.dt_ms * b2.ms
        common = {"dt": self._dt, "codeobj_class": codeobj}
        th = repr(SPIKE_THRESHOLD_MV)
        g = b2.NeuronGroup(n, _MODEL, threshold=f"v >= {th}", reset="v = c\nu = u + d", **common)
        params = spec.neuron_params()
        g.a, g.b, g.c, g.d = params[:, 0], params[:, 1], params[:, 2], params[:, 3]
        g.h = spec.timing.dt_ms / spec.timing.substeps
        g.dt_step = spec.timing.dt_ms
        code = "cur = I_ext + I_syn\nI_syn = 0\n" + _SUBSTEP.format(th=th) * spec.timing.substeps + _RECOVERY
        integrate = g.run_regularly(code, when="groups", **common)
        plastic = b2.Synapses(g[:n_in], g[n_in:], "w_e : 1\nw_i : 1", on_pre="I_syn_post += w_e + w_i", **common)
        pre, post = np.meshgrid(np.arange(n_in), np.arange(spec.n_outputs), indexing="ij")
        plastic.connect(i=pre.ravel(), j=post.ravel())  # synapse k = (k // n_out, k % n_out): weights row-major
        lat = spec.lateral_matrix()
        lo, hi = output_bundle_bounds(spec)  # the kernel's lateral targets: every pair inside a bundle
        src = np.repeat(np.arange(spec.n_outputs), hi - lo)
        dst = np.concatenate([np.arange(a, b) for a, b in zip(lo, hi)])
        lateral = b2.Synapses(g[n_in:], g[n_in:], "w_lat : 1 (constant)", on_pre="I_syn_post += w_lat", **common)
        lateral.connect(i=src, j=dst)
        lateral.w_lat = lat[src, dst]
        plastic.pre.order, lateral.pre.order = 0, 1  # the inputs' pulses are summed first, as in the kernel
        self._spikes = b2.SpikeMonitor(g, codeobj_class=codeobj)
        self._group, self._plastic = g, plastic
        self._net = b2.Network(g, integrate, plastic, lateral, self._spikes)
        self._seen = 0  # spikes of the monitor already handed out

    def _load_weights(self, exc: np.ndarray, inh: np.ndarray) -> None:
        self._plastic.w_e[:] = exc.ravel()
        self._plastic.w_i[:] = inh.ravel()

    def _weight_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        shape = (self.spec.n_inputs, self.spec.n_outputs)
        return np.array(self._plastic.w_e[:]).reshape(shape), np.array(self._plastic.w_i[:]).reshape(shape)

    def _state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._group.v[:], self._group.u[:], self._group.I_syn[:]

    def _reset_state(self, v: np.ndarray, u: np.ndarray) -> None:
        self._group.v[:] = v
        self._group.u[:] = u
        self._group.I_syn[:] = 0.0

    def _new_spikes(self, start_step: int) -> Raster:
        """The spikes recorded since the last call, steps relative to ``start_step`` (absolute Brian2 step)."""
        t = np.asarray(self._spikes.t_[self._seen :])
        i = np.asarray(self._spikes.i[self._seen :], dtype=np.int64)
        self._seen += len(i)
        return Raster(np.rint(t / float(self._dt)).astype(np.int64) - start_step, i)

    def _clock_step(self) -> int:
        return int(round(float(self._net.t) / float(self._dt)))

    def _learn(self, raster: Raster) -> None:
        exc, inh = self._weight_arrays()
        stdp_step(self._rule, self.spec.n_inputs, exc, inh, raster.steps, raster.neurons)
        self._load_weights(exc, inh)

    def _run(self, ext: np.ndarray, n_steps: int, learn: bool) -> Raster:
        start = self._clock_step()
        self._group.I_ext[:] = ext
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
            self._group.I_ext[:] = ext[step // n_steps]

        op = b2.NetworkOperation(boundary, dt=self._dt, when="start")
        self._net.add(op)
        try:
            self._net.run(len(ext) * n_steps * self._dt, namespace={})
        finally:
            self._net.remove(op)
        finish()
        return parts
