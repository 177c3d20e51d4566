"""Neuron models and their registry: ``network.input_neuron.model`` / ``output_neuron.model`` name one.

A new model is a :class:`NeuronModel` subclass in its own module, listed in :data:`NEURON_MODELS`, with its
Numba kernel in :mod:`dmsnn.engine.kernels` (the Brian2 backend reads the model's own statements).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .base import NeuronModel, Parameter
from .izhikevich import SPIKE_THRESHOLD_MV, IzhikevichParams
from .lif import LifParams

NEURON_MODELS: dict[str, type[NeuronModel]] = {m.model: m for m in (IzhikevichParams, LifParams)}
DEFAULT_MODEL = IzhikevichParams.model  # a table without ``model`` is the paper's neuron


def neuron_from_table(table: Mapping[str, Any]) -> NeuronModel:
    """The neuron of a validated config table (``model`` and that model's parameters)."""
    values = dict(table)
    return NEURON_MODELS[values.pop("model", DEFAULT_MODEL)](**values)


__all__ = [
    "DEFAULT_MODEL",
    "NEURON_MODELS",
    "SPIKE_THRESHOLD_MV",
    "IzhikevichParams",
    "LifParams",
    "NeuronModel",
    "Parameter",
    "neuron_from_table",
]
