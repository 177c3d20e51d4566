"""Input layouts: how a task's input variables become input bundles (one module per layout).

``network.layout`` in the config names one of :data:`LAYOUTS`; :func:`make_layout` builds it
from the ``[network]`` settings and the task's dimensions, refusing a size that would not fit
in memory before anything is allocated. A new layout is one module with a :class:`Layout`
subclass, registered here, its settings declared on its fields (:mod:`dmsnn.params`) and listed in
:data:`dmsnn.settings.SECTIONS`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...errors import ConfigError
from .base import Layout, Task, VotingDecoder, data_ranges, theta_name, thetadot_name, xdot_name
from .conjunctive import ConjunctiveLayout
from .separate import InputEncoder, SeparateLayout

LAYOUTS: dict[str, type[Layout]] = {cls.name: cls for cls in (SeparateLayout, ConjunctiveLayout)}
MAX_WEIGHT_BYTES = 4 * 2**30  # the three weight matrices (exc, inh, net) of the engine, float64


def make_layout(net: Mapping[str, Any], task: Task) -> Layout:
    """The layout ``net["layout"]`` for ``task``; ConfigError on an unknown name or a size that does not fit."""
    name = net["layout"]  # its default is the declared one (dmsnn.settings.Network): configs reach here validated
    if name not in LAYOUTS:
        raise ConfigError(f"network.layout must be one of {sorted(LAYOUTS)}, got {name!r}")
    cls = LAYOUTS[name]
    settings, key = cls.settings(net), cls.settings_key
    try:
        n_in = cls.n_input_neurons(settings, task)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    n_out = len(task.outputs) * cls.output_size_of(net)
    need = 3 * 8 * n_in * n_out
    if need > MAX_WEIGHT_BYTES:
        raise ConfigError(
            f"{key}: the {name} layout would have {n_in} input neurons x {n_out} outputs, "
            f"{need / 2**30:.1f} GiB of weights (limit {MAX_WEIGHT_BYTES / 2**30:.0f} GiB); use a smaller grid"
        )
    return cls(task, cls.output_size_of(net), net["tuning_width_steps"], **settings)


__all__ = [
    "LAYOUTS",
    "ConjunctiveLayout",
    "InputEncoder",
    "Layout",
    "SeparateLayout",
    "Task",
    "VotingDecoder",
    "data_ranges",
    "make_layout",
    "theta_name",
    "thetadot_name",
    "xdot_name",
]
