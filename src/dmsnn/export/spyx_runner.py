"""An exported map run by Spyx (JAX), an independent simulator that reads NIR, in dmsnn's servo loop (the ``deploy``
extra): :class:`SpyxRunner` is a :class:`~dmsnn.control.controllers.NetworkRunner`.

Spyx's ``from_nir`` does not compute NIR's LIF equations as written (docs/export.md): per step of dt it computes
V <- beta V + x - s thr with beta = 1 - dt/tau and s = [V > thr] of the V before the step; it reads only tau and
v_threshold of a LIF node (r, v_leak and v_reset are ignored), adds its input x without NIR's factor dt r / tau,
resets by subtracting the threshold, and reads nodes it does not know as nothing. So the graph is not handed over
as exported: :func:`spyx_graph` writes the same network in Spyx's terms, and :class:`SpyxRunner` checks that Spyx
loaded what it was given. In that graph the potentials are v - v_leak (rest at Spyx's 0) and the threshold
v_threshold - v_leak; a Linear node of dt r / tau on the diagonal puts NIR's input factor before the input layer;
the input-to-output weights, their bias and the lateral weights are multiplied by r / tau (a spike's jump in v) and
the bias by dt; the two input-to-output nodes are summed into one Affine (Spyx runs a chain, not parallel edges).
What stays Spyx's own: one Euler step per dt (dmsnn takes four sub-steps), the reset by subtraction (dmsnn sets
v_reset, here equal to v_leak: the overshoot above threshold is kept), the spike reported one step late, float32,
and no refractory period (NIR has none).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..engine import Raster
from ..errors import ConfigError
from .nir_export import MS_TO_S, PER_MS_TO_PER_S, nir_module
from .nir_import import MapGraph

SPYX_DTYPE = np.float32  # what Spyx (JAX's default) computes in
LOAD_RTOL = 1e-6  # Spyx's float32 copy of a parameter against the value given


def spyx_modules() -> tuple[Any, Any, Any]:
    """(jax, flax.nnx, spyx.nir), or a ConfigError saying how to install them."""
    try:
        import jax
        import spyx.nir
        from flax import nnx
    except ImportError:
        raise ConfigError('the deployment check needs Spyx (JAX on the CPU): pip install -e ".[deploy]"') from None
    return jax, nnx, spyx.nir


def _gain(node: Any) -> np.ndarray:
    return np.asarray(node.r, dtype=float) / np.asarray(node.tau, dtype=float)


def _spyx_lif(nir: Any, node: Any) -> Any:
    """A LIF node as Spyx reads it: tau as given, threshold relative to v_leak (Spyx's rest is 0)."""
    tau = np.asarray(node.tau, dtype=float)
    zero = np.zeros_like(tau)
    threshold = np.asarray(node.v_threshold, dtype=float) - np.asarray(node.v_leak, dtype=float)
    return nir.LIF(tau=tau.copy(), r=tau.copy(), v_leak=zero, v_threshold=threshold, v_reset=zero.copy())


def spyx_graph(parts: MapGraph, dt_s: float) -> Any:
    """The map of ``parts`` in Spyx's terms (module docstring), a new graph: Spyx changes the graph it loads."""
    nir = nir_module()
    (_, lif_in), (_, lif_out) = parts.input_lif, parts.output_lif
    n_in, n_out = np.size(lif_in.tau), np.size(lif_out.tau)
    g_out = _gain(lif_out)[:, None]
    weight = sum(np.asarray(n.weight, dtype=float) for _, n in parts.feedforward)
    bias = sum((np.asarray(n.bias, dtype=float) for _, n in parts.feedforward if hasattr(n, "bias")), np.zeros(n_out))
    lateral = np.zeros((n_out, n_out)) if parts.lateral is None else np.asarray(parts.lateral[1].weight, dtype=float)
    nodes = {
        "input": nir.Input(input_type={"input": np.array([n_in])}),
        "input_gain": nir.Linear(weight=np.diag(dt_s * _gain(lif_in))),
        "input_neurons": _spyx_lif(nir, lif_in),
        "synapses": nir.Affine(weight=g_out * weight, bias=dt_s * g_out[:, 0] * bias),
        "output_neurons": _spyx_lif(nir, lif_out),
        "lateral": nir.Linear(weight=g_out * lateral),
        "output": nir.Output(output_type={"output": np.array([n_out])}),
    }
    edges = [
        ("input", "input_gain"),
        ("input_gain", "input_neurons"),
        ("input_neurons", "synapses"),
        ("synapses", "output_neurons"),
        ("output_neurons", "lateral"),
        ("lateral", "output_neurons"),
        ("output_neurons", "output"),
    ]
    return nir.NIRGraph(nodes=nodes, edges=edges)


def reset_differences(parts: MapGraph) -> list[str]:
    """The layers whose v_reset is not their v_leak: Spyx's subtractive reset cannot bring them to v_reset."""
    out = []
    for name, node in (parts.input_lif, parts.output_lif):
        if not np.allclose(node.v_reset, node.v_leak):
            out.append(f"{name}: v_reset differs from v_leak; Spyx resets to (v - v_threshold), not v_reset")
    return out


class SpyxRunner:
    """The map of a NIR file stepped by Spyx's modules, keeping its state between runs as a simulator does.

    ``run`` takes dmsnn's external currents (n_inputs + n_outputs,) in mV/ms, feeds the inputs' part to the graph's
    Input (as mV/s), and leaves the outputs' part to the graph (their tonic bias is the Affine's bias). The raster
    numbers neurons as dmsnn does: inputs, then outputs."""

    def __init__(self, parts: MapGraph, dt_ms: float) -> None:
        jax, nnx, spyx_nir = spyx_modules()
        self.n_inputs = int(np.size(parts.input_lif[1].tau))
        self.n_outputs = int(np.size(parts.output_lif[1].tau))
        self.dt_ms = float(dt_ms)
        self.graph = spyx_graph(parts, self.dt_ms * MS_TO_S)
        expected = self._expected(self.graph)
        model, _ = spyx_nir.from_nir(self.graph, np.zeros((1, 1, self.n_inputs), SPYX_DTYPE), dt=self.dt_ms * MS_TO_S)
        self._check_loaded(model, expected, nnx.Variable)
        self._jax = jax
        self._graphdef, self._params = nnx.split(model)
        self._initial = model.initial_state(1)
        self._carry = self._initial
        self._step = jax.jit(self._scan, static_argnums=3)

    @staticmethod
    def _expected(graph: Any) -> list[tuple[str, dict[str, np.ndarray]]]:
        """What Spyx's modules must hold after loading ``graph``, in chain order: (module kind, parameters)."""
        n = graph.nodes
        return [
            ("Linear", {"kernel": n["input_gain"].weight.T}),
            ("LIF", {"threshold": n["input_neurons"].v_threshold}),
            ("Linear", {"kernel": n["synapses"].weight.T, "bias": n["synapses"].bias}),
            ("RLIF", {"threshold": n["output_neurons"].v_threshold, "recurrent_w": n["lateral"].weight.T}),
        ]

    @staticmethod
    def _check_loaded(model: Any, expected: list[tuple[str, dict[str, np.ndarray]]], variable: type) -> None:
        """RuntimeError unless Spyx built the chain of ``expected`` with those parameters (it skips what it does not
        know without a word)."""
        layers = list(model.layers)
        kinds = [type(layer).__name__ for layer in layers]
        if kinds != [k for k, _ in expected]:
            raise RuntimeError(f"Spyx built the modules {kinds} from the graph, not {[k for k, _ in expected]}")
        for layer, (kind, params) in zip(layers, expected):
            for name, want in params.items():
                value = getattr(layer, name)
                got = np.asarray(value[...] if isinstance(value, variable) else value)
                if not np.allclose(np.broadcast_to(got, np.shape(want)), want, rtol=LOAD_RTOL, atol=1e-9):
                    raise RuntimeError(f"Spyx loaded {kind}.{name} other than the graph gives it")

    def _scan(self, params: Any, carry: Any, x: Any, n_steps: int) -> Any:
        """``n_steps`` of Spyx's modules under the constant input ``x`` (1, n_inputs); each stateful module's spikes."""
        from flax import nnx

        model = nnx.merge(self._graphdef, params)

        def step(state: Any, _: Any) -> Any:
            h, new, spikes = x, [], []
            for layer, s in zip(model.layers, state):
                if s is None:
                    h = layer(h)
                    new.append(None)
                else:
                    h, s_next = layer(h, s)
                    new.append(s_next)
                    spikes.append(h[0])
            return new, spikes

        return self._jax.lax.scan(step, carry, None, length=n_steps)

    def reset(self) -> None:
        self._carry = self._initial

    def run(self, external: np.ndarray, n_steps: int) -> Raster:
        if n_steps == 0:
            return Raster(np.empty(0, np.int64), np.empty(0, np.int64))
        x = (PER_MS_TO_PER_S * np.asarray(external, dtype=float)[: self.n_inputs]).astype(SPYX_DTYPE)[None, :]
        self._carry, (s_in, s_out) = self._step(self._params, self._carry, x, int(n_steps))
        spikes = np.concatenate([np.asarray(s_in), np.asarray(s_out)], axis=1) > 0
        steps, neurons = np.nonzero(spikes)
        return Raster(steps.astype(np.int64), neurons.astype(np.int64))
