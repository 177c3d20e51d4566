"""The sidecar of an exported NIR graph: what a NIR file cannot say about a dmsnn map, in a small JSON file beside it.

NIR describes the network; its metadata is informational only, and it has no place for how values become input
currents, how output spikes become joint velocities, the control period or the refractory period of dmsnn's LIF
neuron. The sidecar (``MAP.nir.json`` beside ``MAP.nir``) holds those, the SHA-256 of the graph file it belongs to,
and the trained model's record less its weights (config, bundle ranges, linear map, coding transform, training
postures), from which :mod:`.nir_import` rebuilds a model dmsnn servos. docs/export.md describes every key.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import ModelFileError
from ..model.network import NetworkSpec
from ..trained import TrainedModel

FORMAT = "dmsnn-nir-sidecar"
FORMAT_VERSION = 1
MAX_SIDECAR_BYTES = 64 << 20  # the record of a 20000-input conjunctive map's encoder is a few MB


def sidecar_path(nir_path: str | Path) -> Path:
    """Where the sidecar of ``nir_path`` lives: the same name with ``.json`` added (``MAP.nir.json``)."""
    nir_path = Path(nir_path)
    return nir_path.with_name(nir_path.name + ".json")


def file_sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _code_record(code: Any) -> dict[str, Any]:
    """A bundle code's parameters and, where it has them, its neurons' preferred values."""
    out: dict[str, Any] = {"kind": type(code).__name__, **asdict(code)}
    centers = getattr(code, "centers", None)
    if centers is not None:
        out["centers"] = np.asarray(centers).tolist()
    sigma = getattr(code, "sigma", None)
    if sigma is not None:
        out["sigma"] = float(sigma)
    return out


def _bundles(spec: NetworkSpec, role: str, peak_per_s: float | None = None) -> list[dict[str, Any]]:
    """Each bundle of ``role``: its neurons' index range in its layer, its codes and (inputs) its peak current."""
    bundles = spec.inputs if role == "input" else spec.outputs
    rows, start = [], 0
    for b in bundles:
        row: dict[str, Any] = {
            "bundle": b.name,
            "neurons": [start, start + b.size],
            "codes": [_code_record(c) for c in b.codes],
        }
        if peak_per_s is not None:
            row["peak_current_mV_per_s"] = peak_per_s * b.neuron.bifurcation_current
        rows.append(row)
        start += b.size
    return rows


def build_sidecar(model: TrainedModel, graph_bytes: bytes, graph_name: str, approximations: list[str]) -> dict:
    """The sidecar of ``model`` exported as the graph file ``graph_bytes`` named ``graph_name``."""
    spec = model.spec
    ctrl = model.settings.control
    dt = spec.timing.dt_ms
    neurons = {role: b.neuron for role, b in (("input_neurons", spec.inputs[0]), ("output_neurons", spec.outputs[0]))}
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "dmsnn_version": __version__,
        "graph": {"file": graph_name, "sha256": file_sha256(graph_bytes)},
        "units": {
            "time": "s",
            "potential": "mV",
            "current": "mV/s (dmsnn's mV/ms x 1000; LIF r = tau, so tau dv/dt = v_leak - v + tau I)",
            "weight": "mV: the jump in v one spike causes (dmsnn's one-step pulse of w mV/ms for dt ms: w dt)",
        },
        "control": {
            "dt_ms": dt,
            "period_ms": ctrl.period_ms,
            "steps_per_period": max(1, int(round(ctrl.period_ms / dt))),
            "readout_ms": ctrl.readout_ms,
            "warmup_ms": ctrl.warmup_ms,
        },
        "layout": model.layout.name,
        "encoder": {
            "inputs": _bundles(spec, "input", 1e3 * spec.drive.input_current),
            "input_floor": spec.drive.input_floor,
            "activation": "product of the codes' Gaussian tuning curves; current = peak x activation",
        },
        "decoder": {
            "outputs": _bundles(spec, "output"),
            "rule": "central-neuron voting: sum(centre x count) / sum(count) over the readout window, per bundle",
            "window_ms": ctrl.readout_ms,
        },
        "not_in_nir": {
            "t_ref_ms": {name: getattr(n, "t_ref", 0.0) for name, n in neurons.items()},
            "euler_substeps": spec.timing.substeps,
        },
        "approximations": approximations,
        "model": {
            "config": model.settings.to_dict(),
            "ranges": model.ranges,
            "reference_speed_m_s": model.reference_speed_m_s,
            "iterations": model.iterations,
            "meta": model.meta,
            "linear_map": model.linear_map.tolist(),
            "xdot_transform": model.xdot_transform.tolist(),
            "posture_theta": None if model.postures is None else model.postures.theta.tolist(),
            "posture_x": None if model.postures is None else model.postures.x.tolist(),
        },
    }


def read_sidecar(nir_path: Path, graph_bytes: bytes, given: str | Path | None = None) -> dict[str, Any]:
    """The sidecar of ``nir_path``, checked: present, JSON, this format (ModelFileError naming the file otherwise).

    ``given``: a sidecar named by the caller, for a graph another tool wrote or changed (its graph need only fit
    the network the sidecar describes, which the importer checks); without it, the one beside ``nir_path``, which
    must have been written for these very graph bytes (its SHA-256)."""
    path = sidecar_path(nir_path) if given is None else Path(given)
    if not path.is_file():
        raise ModelFileError(
            f"{nir_path}: its sidecar {path.name} is missing; a NIR file alone does not say how values become "
            "input currents nor how spikes become joint velocities (docs/export.md)"
        )
    if path.stat().st_size > MAX_SIDECAR_BYTES:
        raise ModelFileError(f"sidecar {path} is {path.stat().st_size} bytes; at most {MAX_SIDECAR_BYTES} expected")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"sidecar {path} is not JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ModelFileError(f"sidecar {path} is not a dmsnn NIR sidecar (format {FORMAT!r})")
    if data.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(
            f"sidecar {path}: format_version {data.get('format_version')!r}; this dmsnn reads {FORMAT_VERSION}"
        )
    graph = data.get("graph")
    if given is None and (not isinstance(graph, dict) or graph.get("sha256") != file_sha256(graph_bytes)):
        raise ModelFileError(
            f"sidecar {path} was written for another graph than {nir_path} (SHA-256 differs): export the pair "
            "again, or name the sidecar to use (--sidecar) if this graph was made to fit it"
        )
    for key in ("control", "model", "not_in_nir"):
        if not isinstance(data.get(key), dict):
            raise ModelFileError(f"sidecar {path}: missing the table {key!r}")
    return data
