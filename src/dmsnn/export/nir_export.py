"""A trained LIF map as a NIR graph (the ``nir`` package, the ``export`` extra): ``dmsnn export MODEL --nir OUT``.

The graph is the control network, frozen (docs/export.md)::

    input -> input_neurons -> excitatory (Affine, carries the outputs' tonic bias) -> output_neurons -> output
                           -> inhibitory (Linear) ------------------------------>
                                                              output_neurons -> lateral (Linear) -> output_neurons

Units: time in s, potentials in mV. dmsnn's LIF, dv/dt = (v_rest - v)/tau_m + I with I in mV/ms, is NIR's
tau dv/dt = (v_leak - v) + r I with tau = tau_m, r = tau, v_leak = v_rest and I in mV/s (x 1000). A dmsnn synapse
is a current pulse of w mV/ms for the step after the spike, w dt mV in all; in NIR a spike is a Dirac impulse,
so its Linear weight is w dt mV, the jump in v it causes. What this cannot carry (the refractory period, the
one-step latency, the Euler sub-steps) is listed by :func:`approximations` and in the sidecar.
An Izhikevich network is refused: NIR has no neuron with its quadratic voltage term and recovery variable.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import ConfigError
from ..model.network import NetworkSpec
from ..outputs import atomic_write, write_json
from ..trained import TrainedModel
from .sidecar import build_sidecar, sidecar_path

MS_TO_S = 1e-3
PER_MS_TO_PER_S = 1e3  # a current in mV/ms as mV/s
NODES = ("input", "input_neurons", "excitatory", "inhibitory", "output_neurons", "lateral", "output")
EDGES = (
    ("input", "input_neurons"),
    ("input_neurons", "excitatory"),
    ("input_neurons", "inhibitory"),
    ("excitatory", "output_neurons"),
    ("inhibitory", "output_neurons"),
    ("output_neurons", "lateral"),
    ("lateral", "output_neurons"),
    ("output_neurons", "output"),
)


def nir_module() -> Any:
    """The ``nir`` package, or a ConfigError saying how to install it."""
    try:
        import nir
    except ImportError:
        raise ConfigError('NIR export and import need the nir package: pip install -e ".[export]"') from None
    return nir


def refuse_unexportable(spec: NetworkSpec) -> None:
    """ConfigError unless both populations are LIF: NIR's neurons (LIF, CubaLIF, IF, LI, I) are linear below
    threshold, and the Izhikevich neuron's 0.04 v^2 term and recovery variable u have no NIR primitive."""
    for role in ("input", "output"):
        model = spec.population_model(role)
        if model != "lif":
            raise ConfigError(
                f"the {role} neurons are {model}: NIR has no Izhikevich neuron (its neurons LIF, CubaLIF, IF, LI and "
                "I are linear below threshold; nothing in NIR 1.0 composes the quadratic v^2 term and the recovery "
                "variable u), so the map cannot be exported faithfully. Train with LIF neurons: the planar2dof-lif "
                'or ur3-kinematic-lif preset, or --set network.input_neuron={model="lif", ...} and output_neuron'
            )


def approximations(spec: NetworkSpec) -> list[str]:
    """What the NIR graph does not carry exactly, for this network (docs/export.md)."""
    dt = spec.timing.dt_ms
    out = [
        f"synapse: dmsnn delivers a spike as a current pulse over the next {dt:g} ms step (w mV/ms); NIR as an "
        "impulse of the same area (w dt mV) at the spike: the same charge, up to one step earlier, and it is not "
        "leaked during the step",
        f"integration: dmsnn advances v by {spec.timing.substeps} forward-Euler sub-steps per {dt:g} ms step; NIR "
        "states the continuous equations, each simulator discretises them its own way",
        "threshold: dmsnn spikes at v >= v_th, NIR's LIF at v > v_threshold",
    ]
    for role, bundle in (("input", spec.inputs[0]), ("output", spec.outputs[0])):
        t_ref = getattr(bundle.neuron, "t_ref", 0.0)
        if t_ref > 0:
            out.append(
                f"refractory period: the {role} neurons hold v at v_reset for {t_ref:g} ms after a spike; NIR's LIF "
                "has no refractory period (kept in the sidecar: not_in_nir.t_ref_ms)"
            )
    return out


def _lif(nir: Any, bundles: tuple) -> Any:
    """The NIR LIF node of a population: dmsnn's parameters per neuron, in NIR's units (s, mV)."""
    rows = [(b.neuron.tau_m * MS_TO_S, b.neuron.v_rest, b.neuron.v_th, b.neuron.v_reset, b.size) for b in bundles]
    tau, v_leak, v_th, v_reset = (np.concatenate([np.full(r[4], r[k]) for r in rows]) for k in range(4))
    return nir.LIF(tau=tau, r=tau.copy(), v_leak=v_leak, v_threshold=v_th, v_reset=v_reset)


def to_nir(model: TrainedModel) -> Any:
    """The control network of ``model`` as a ``nir.NIRGraph`` (the weights it servos with, frozen)."""
    nir = nir_module()
    spec = model.spec
    refuse_unexportable(spec)
    dt = spec.timing.dt_ms
    w = model.presentation.control_weights(model.weights)
    nodes = {
        "input": nir.Input(input_type={"input": np.array([spec.n_inputs])}),
        "input_neurons": _lif(nir, spec.inputs),
        "excitatory": nir.Affine(weight=(w.exc * dt).T.copy(), bias=PER_MS_TO_PER_S * spec.bias_currents()),
        "inhibitory": nir.Linear(weight=(w.inh * dt).T.copy()),
        "output_neurons": _lif(nir, spec.outputs),
        "lateral": nir.Linear(weight=(spec.lateral_matrix() * dt).T.copy()),
        "output": nir.Output(output_type={"output": np.array([spec.n_outputs])}),
    }
    metadata = {
        "source": f"dmsnn {__version__}",
        "units": "time s, potential mV, current mV/s, Linear and Affine weights mV per spike",
        "sidecar": "the encoder, decoder and control period are in the .json file beside this one (docs/export.md)",
    }
    return nir.NIRGraph(nodes=nodes, edges=list(EDGES), metadata=metadata)


def graph_bytes(graph: Any) -> bytes:
    """``graph`` as the bytes of a NIR (HDF5) file, as ``nir.write`` writes it."""
    nir = nir_module()
    buffer = io.BytesIO()
    nir.write(buffer, graph)
    return buffer.getvalue()


def export_nir(model: TrainedModel, out: str | Path) -> tuple[Path, Path]:
    """Write ``model`` as the NIR file ``out`` and its sidecar (``out`` + ``.json``), each atomically; the sidecar
    first, so that a graph never stands without the sidecar written for it. Returns both paths."""
    out = Path(out)
    graph = to_nir(model)
    data = graph_bytes(graph)
    side = sidecar_path(out)
    write_json(side, build_sidecar(model, data, out.name, approximations(model.spec)))
    atomic_write(out, lambda fh: fh.write(data))
    return out, side
