"""A NIR file back into a model dmsnn servos: :func:`read_nir_model`, ``dmsnn import MAP.nir --out MODEL.npz``.

The graph may be dmsnn's own (:mod:`.nir_export`) or another tool's, found by its shape, not its node names: one
Input feeding a LIF layer (the input neurons), one or two Linear/Affine nodes from it to a second LIF layer (the
output neurons), optionally a Linear/Affine from that layer to itself (the lateral inhibition), and one Output
reading it. The sidecar says how values become currents and spikes joint velocities (:mod:`.sidecar`). Every
problem, an unknown node type, a shape that does not fit, a NaN parameter, a truncated HDF5 file, is a
ModelFileError naming the file and the node, raised before anything is written.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import validate, with_defaults
from ..engine import Weights
from ..errors import ConfigError, ModelFileError
from ..settings_tree import load_settings
from ..trained import PostureRecord, TrainedModel
from .nir_export import MS_TO_S, PER_MS_TO_PER_S, nir_module
from .sidecar import read_sidecar

SUPPORTED = ("Input", "Output", "LIF", "Linear", "Affine")  # the node types a dmsnn map is made of
LIF_FIELDS = ("tau", "r", "v_leak", "v_threshold", "v_reset")
MAX_NIR_BYTES = 4 << 30
SAME_VALUE_RTOL = 1e-9  # a graph's value equal to the sidecar's up to the units' conversion


@dataclass(frozen=True)
class MapGraph:
    """The parts of a NIR graph that make a dmsnn map (names as the file gives them)."""

    input_lif: tuple[str, Any]
    output_lif: tuple[str, Any]
    feedforward: tuple[tuple[str, Any], ...]  # Linear/Affine nodes from the input to the output layer
    lateral: tuple[str, Any] | None


def _problem(path: Path, node: str, what: str) -> ModelFileError:
    return ModelFileError(f"NIR file {path}: node {node!r} {what}")


def _node_types(path: Path) -> dict[str, str]:
    """Each top-level node's type, read from the HDF5 file itself (before ``nir.read`` builds anything), so that a
    truncated file or an unknown node is refused naming the file and the node."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            nodes = f["node"]["nodes"]
            return {name: _text(nodes[name]["type"][()]) for name in nodes}
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(
            f"NIR file {path} is not a readable NIR graph (an HDF5 file with node/nodes; truncated or corrupt?): {exc}"
        ) from None


def _text(value: Any) -> str:
    return value.decode("utf-8", errors="replace") if isinstance(value, bytes) else str(value)


def read_nir_graph(path: str | Path) -> Any:
    """``nir.read`` of ``path`` after checking that it is an HDF5 NIR file whose nodes are all of :data:`SUPPORTED`
    types; ModelFileError naming the file (and the node) otherwise."""
    nir = nir_module()
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"NIR file {path} does not exist or is not a file")
    if path.stat().st_size > MAX_NIR_BYTES:
        raise ModelFileError(f"NIR file {path} is {path.stat().st_size} bytes; a dmsnn map is at most {MAX_NIR_BYTES}")
    for name, kind in _node_types(path).items():
        if kind not in SUPPORTED:
            raise _problem(
                path, name, f"is of type {kind[:40]!r}; a dmsnn map is made of {', '.join(SUPPORTED)} nodes only"
            )
    try:
        return nir.read(path)
    except (AssertionError, KeyError, TypeError, ValueError, OSError, NotImplementedError) as exc:
        raise ModelFileError(f"NIR file {path}: nir.read refused it ({type(exc).__name__}: {exc})") from None


def _finite(path: Path, name: str, node: Any, fields: tuple[str, ...]) -> None:
    for field in fields:
        value = np.asarray(getattr(node, field), dtype=float)
        if not np.all(np.isfinite(value)):
            raise _problem(path, name, f"has NaN or inf in {field}")


def parse_map(path: Path, graph: Any) -> MapGraph:
    """The map's parts of ``graph`` by their shape (module docstring); ModelFileError naming the node that does not
    fit."""
    nir = nir_module()
    kinds = {name: type(node).__name__ for name, node in graph.nodes.items()}
    for name, kind in kinds.items():
        if kind not in SUPPORTED:
            raise _problem(path, name, f"is of type {kind!r}; a dmsnn map is made of {', '.join(SUPPORTED)} only")
        node = graph.nodes[name]
        if kind == "LIF":
            _finite(path, name, node, LIF_FIELDS)
            shapes = {np.shape(getattr(node, f)) for f in LIF_FIELDS}
            if len(shapes) != 1 or len(shapes.pop()) != 1:
                raise _problem(path, name, "must hold one value per neuron in each of " + ", ".join(LIF_FIELDS))
            if not np.all(np.asarray(node.tau) > 0):
                raise _problem(path, name, "has a time constant tau <= 0")
        elif kind in ("Linear", "Affine"):
            _finite(path, name, node, ("weight", "bias") if kind == "Affine" else ("weight",))
            if np.ndim(node.weight) != 2:
                raise _problem(
                    path, name, f"has a weight of shape {np.shape(node.weight)}; a (out, in) matrix expected"
                )
    succ: dict[str, list[str]] = {n: [] for n in graph.nodes}
    pred: dict[str, list[str]] = {n: [] for n in graph.nodes}
    for a, b in graph.edges:
        succ[a].append(b)
        pred[b].append(a)
    inputs = [n for n in graph.nodes if isinstance(graph.nodes[n], nir.Input)]
    outputs = [n for n in graph.nodes if isinstance(graph.nodes[n], nir.Output)]
    if len(inputs) != 1 or len(outputs) != 1:
        raise ModelFileError(
            f"NIR file {path}: a dmsnn map has one Input and one Output node, got inputs {inputs}, outputs {outputs}"
        )
    (inp,), (outp,) = inputs, outputs
    if len(succ[inp]) != 1 or kinds[succ[inp][0]] != "LIF":
        raise _problem(path, inp, f"must feed one LIF node (the input neurons), feeds {succ[inp]}")
    if len(pred[outp]) != 1 or kinds[pred[outp][0]] != "LIF":
        raise _problem(path, outp, f"must read one LIF node (the output neurons), reads {pred[outp]}")
    lif_in, lif_out = succ[inp][0], pred[outp][0]
    if lif_in == lif_out:
        raise _problem(path, lif_in, "is both the input and the output layer; a dmsnn map has two layers")
    feedforward, lateral = [], None
    for name, kind in kinds.items():
        if name in (inp, outp, lif_in, lif_out):
            continue
        if kind not in ("Linear", "Affine"):
            raise _problem(path, name, f"({kind}) is neither the input nor the output layer")
        if pred[name] == [lif_in] and succ[name] == [lif_out]:
            feedforward.append((name, graph.nodes[name]))
        elif pred[name] == [lif_out] and succ[name] == [lif_out] and lateral is None:
            lateral = (name, graph.nodes[name])
        else:
            raise _problem(
                path,
                name,
                f"connects {pred[name]} to {succ[name]}; a weight node of a dmsnn map connects the input "
                f"layer {lif_in!r} to the output layer {lif_out!r}, or the output layer to itself (once)",
            )
    if not 1 <= len(feedforward) <= 2:
        raise ModelFileError(
            f"NIR file {path}: one or two weight nodes from {lif_in!r} to {lif_out!r} expected, got {len(feedforward)}"
        )
    expected = set(map_edges(inp, lif_in, lif_out, outp, [n for n, _ in feedforward], lateral))
    extra = [e for e in graph.edges if tuple(e) not in expected]
    if extra:
        raise _problem(path, extra[0][0], f"has an edge {tuple(extra[0])} a dmsnn map does not have")
    return MapGraph((lif_in, graph.nodes[lif_in]), (lif_out, graph.nodes[lif_out]), tuple(feedforward), lateral)


def map_edges(
    inp: str, lif_in: str, lif_out: str, outp: str, ff: list[str], lateral: tuple[str, Any] | None
) -> list[tuple[str, str]]:
    """The edges a map with these node names has."""
    edges = [(inp, lif_in), (lif_out, outp)]
    edges += [(lif_in, n) for n in ff] + [(n, lif_out) for n in ff]
    if lateral is not None:
        edges += [(lif_out, lateral[0]), (lateral[0], lif_out)]
    return edges


def _uniform(path: Path, name: str, node: Any, field: str) -> float:
    values = np.asarray(getattr(node, field), dtype=float)
    if not np.all(values == values[0]):
        raise _problem(path, name, f"has {field} differing between neurons; dmsnn gives each layer one neuron model")
    return float(values[0])


def _neuron_table(path: Path, name: str, node: Any, table: dict[str, Any]) -> dict[str, Any]:
    """The config's LIF table with the graph's parameters (the sidecar's own value where they agree up to the unit
    conversion, so that dmsnn's own file comes back bit for bit); t_ref, which NIR lacks, stays the sidecar's."""
    if table.get("model") != "lif":
        raise ModelFileError(f"NIR file {path}: the sidecar's network has {table.get('model')!r} neurons, not LIF")
    given = {
        "tau_m": _uniform(path, name, node, "tau") / MS_TO_S,
        "v_rest": _uniform(path, name, node, "v_leak"),
        "v_th": _uniform(path, name, node, "v_threshold"),
        "v_reset": _uniform(path, name, node, "v_reset"),
    }
    out = dict(table)
    for key, value in given.items():
        if not np.isclose(value, float(table[key]), rtol=SAME_VALUE_RTOL, atol=0.0):
            out[key] = value
    return out


def _gain(node: Any) -> np.ndarray:
    """r / tau per neuron: a NIR current I moves v at (r / tau) I; dmsnn's file has r = tau (gain 1)."""
    return np.asarray(node.r, dtype=float) / np.asarray(node.tau, dtype=float)


def _split(path: Path, ff: tuple[tuple[str, Any], ...], n_out: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(excitatory, inhibitory) weights (n_out, n_in) in mV per spike and the bias (mV/s) of the feed-forward nodes:
    two nodes are the excitatory (all >= 0) and the inhibitory (all <= 0) synapses; one node's weights are split by
    sign (the same net weight, which is what the network runs on)."""
    bias = sum((np.asarray(n.bias, dtype=float) for _, n in ff if hasattr(n, "bias")), np.zeros(n_out))
    mats = [(name, np.asarray(n.weight, dtype=float)) for name, n in ff]
    if len(mats) == 1:
        w = mats[0][1]
        return np.maximum(w, 0.0), np.minimum(w, 0.0), bias
    for (_, a), (_, b) in (mats, mats[::-1]):
        if np.all(a >= 0) and np.all(b <= 0):
            return a, b, bias
    raise _problem(
        path,
        mats[0][0],
        f"and {mats[1][0]!r}: of two weight nodes one must be excitatory (all >= 0) and one inhibitory (all <= 0)",
    )


def read_nir_model(path: str | Path, sidecar: str | Path | None = None) -> TrainedModel:
    """The model a NIR file and its sidecar describe, ready to servo (``sidecar``: see :func:`.read_sidecar`).

    The weights, neuron parameters and bias come from the graph; the encoder, decoder, robot and t_ref from the
    sidecar. The graph's lateral weights and bias must be those the sidecar's config gives (dmsnn computes them from
    ``network.inhibition`` and ``network.drive``). ModelFileError naming the node for anything that does not fit."""
    path = Path(path)
    graph = read_nir_graph(path)
    side = read_sidecar(path, path.read_bytes(), sidecar)
    parts = parse_map(path, graph)
    record = side["model"]
    try:
        cfg = validate(with_defaults(record["config"]))
        net = dict(cfg["network"])
        for key, (name, node) in (("input_neuron", parts.input_lif), ("output_neuron", parts.output_lif)):
            net[key] = _neuron_table(path, name, node, cfg["network"][key])
        cfg = validate({**cfg, "network": net})
        postures = None
        if record.get("posture_theta") is not None:
            postures = PostureRecord(np.array(record["posture_theta"], float), np.array(record["posture_x"], float))
        model = TrainedModel(  # its weights are the graph's, set once the graph is checked against its network
            load_settings(cfg),
            record["ranges"],
            Weights(np.zeros((0, 0)), np.zeros((0, 0))),
            float(record["reference_speed_m_s"]),
            int(record["iterations"]),
            np.array(record["linear_map"], dtype=float),
            np.array(record["xdot_transform"], dtype=float),
            {**record.get("meta", {}), "imported_from": path.name},
            postures=postures,
        )
        spec = model.spec
    except (ConfigError, KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"NIR file {path}: its sidecar holds no valid model ({exc})") from None
    return _with_graph_weights(path, model, spec, parts)


def _with_graph_weights(path: Path, model: TrainedModel, spec: Any, parts: MapGraph) -> TrainedModel:
    """``model`` with the graph's weights, after checking the graph's shapes, bias and lateral weights against it."""
    (in_name, lif_in), (out_name, lif_out) = parts.input_lif, parts.output_lif
    for name, node, n in ((in_name, lif_in, spec.n_inputs), (out_name, lif_out, spec.n_outputs)):
        if np.shape(node.tau) != (n,):
            raise _problem(path, name, f"has {np.size(node.tau)} neurons; the sidecar's network has {n} in that layer")
    if not np.allclose(_gain(lif_in), 1.0, rtol=SAME_VALUE_RTOL, atol=0.0):
        raise _problem(
            path,
            in_name,
            "has r != tau: its input currents would be scaled, and the sidecar's encoder gives them "
            "as they are (r = tau)",
        )
    for name, node in parts.feedforward:
        if np.shape(node.weight) != (spec.n_outputs, spec.n_inputs):
            raise _problem(
                path,
                name,
                f"has a weight of shape {np.shape(node.weight)}; ({spec.n_outputs}, {spec.n_inputs}) "
                "expected (outputs, inputs)",
            )
    gain = _gain(lif_out)[:, None]  # the jump in v a NIR weight of 1 causes, per output neuron
    dt = spec.timing.dt_ms
    exc, inh, bias = _split(path, parts.feedforward, spec.n_outputs)
    bias_per_ms = gain[:, 0] * bias / PER_MS_TO_PER_S
    if not np.allclose(bias_per_ms, spec.bias_currents(), rtol=SAME_VALUE_RTOL, atol=1e-12):
        raise _problem(
            path,
            parts.feedforward[0][0],
            "carries a bias that is not the outputs' tonic current the sidecar's config "
            "gives (network.drive.output_bias x I*)",
        )
    lateral = np.zeros((spec.n_outputs, spec.n_outputs))
    if parts.lateral is not None:
        name, node = parts.lateral
        if np.shape(node.weight) != lateral.shape:
            raise _problem(path, name, f"has a weight of shape {np.shape(node.weight)}; {lateral.shape} expected")
        lateral = (gain * np.asarray(node.weight, dtype=float)).T / dt
    if not np.allclose(lateral, spec.lateral_matrix(), rtol=SAME_VALUE_RTOL, atol=1e-12):
        raise _problem(
            path,
            parts.lateral[0] if parts.lateral else out_name,
            "does not hold the lateral inhibition the sidecar's "
            "config gives (network.inhibition); dmsnn computes it from there",
        )
    scale = model.presentation.weight_scale
    w_exc, w_inh = (gain * exc).T / dt / scale, (gain * inh).T / dt / scale
    c_e, c_i = spec.synapses.c_e, spec.synapses.c_i
    tol = 1e-9 * max(1.0, c_e, -c_i)
    if w_exc.min() < -tol or w_exc.max() > c_e + tol or w_inh.max() > tol or w_inh.min() < c_i - tol:
        raise _problem(
            path,
            parts.feedforward[0][0],
            f"holds weights outside dmsnn's bounds: excitatory in [{w_exc.min():g}, "
            f"{w_exc.max():g}] mV/ms (allowed [0, {c_e:g}]), inhibitory in [{w_inh.min():g}, {w_inh.max():g}] "
            f"(allowed [{c_i:g}, 0])",
        )
    model.weights = Weights(np.clip(w_exc, 0.0, c_e), np.clip(w_inh, c_i, 0.0))
    return model
