"""Neuron models and their registry: ``network.input_neuron.model`` / ``output_neuron.model`` name one.

A new model is a :class:`NeuronModel` subclass in its own module, listed in :data:`NEURON_MODELS`, with its
Numba kernel in :mod:`dmsnn.engine.kernels` (the Brian2 backend reads the model's own statements).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...errors import ConfigError
from ...params import Check, number
from .base import NeuronModel, Parameter
from .izhikevich import SPIKE_THRESHOLD_MV, IzhikevichParams
from .lif import LifParams

NEURON_MODELS: dict[str, type[NeuronModel]] = {m.model: m for m in (IzhikevichParams, LifParams)}
DEFAULT_MODEL = IzhikevichParams.model  # a table without ``model`` is the paper's neuron


def neuron_from_table(table: Mapping[str, Any]) -> NeuronModel:
    """The neuron of a validated config table (``model`` and that model's parameters)."""
    values = dict(table)
    return NEURON_MODELS[values.pop("model", DEFAULT_MODEL)](**values)


def _check_table(field: str, value: Any) -> dict[str, Any]:
    """A neuron table: ``model`` (default izhikevich) and exactly that model's parameters, each in its range."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"{field} must be a table of neuron parameters, got {value!r}")
    name = value.get("model", DEFAULT_MODEL)
    if name not in NEURON_MODELS:
        raise ConfigError(f"{field}.model must be one of {list(NEURON_MODELS)}, got {name!r}")
    model = NEURON_MODELS[name]
    keys = [p.name for p in model.parameters]
    if set(value) - {"model"} != set(keys):
        raise ConfigError(
            f"{field} ({name}) must have exactly the keys {', '.join(keys)}, got {sorted(value)}; a table that "
            f'changes the model replaces the old one, so give it whole: {field}={{model = "{name}", ...}}'
        )
    out = {"model": name} if "model" in value else {}
    for p in model.parameters:
        out[p.name] = number(p.lo, p.hi, lo_open=p.lo_open)(f"{field}.{p.name}", value[p.name])
    try:
        neuron_from_table(out)
    except ValueError as exc:
        raise ConfigError(f"{field}: {exc}") from exc
    return out


NEURON_TABLE = Check(
    _check_table, "a table: model (" + ", ".join(f'"{m}"' for m in NEURON_MODELS) + ") and its parameters"
)

__all__ = [
    "DEFAULT_MODEL",
    "NEURON_MODELS",
    "NEURON_TABLE",
    "SPIKE_THRESHOLD_MV",
    "IzhikevichParams",
    "LifParams",
    "NeuronModel",
    "Parameter",
    "neuron_from_table",
]
