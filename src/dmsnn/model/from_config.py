"""Network descriptions from a validated config: the layout, then the spec with every section's settings."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError
from .layouts import Layout, Task, make_layout
from .layouts.base import Ranges
from .network import Bundle, DriveSpec, InhibitionSpec, NetworkSpec, SynapseSpec, TimingSpec
from .neurons import neuron_from_table
from .stdp import StdpRule


def spec_from_config(net: Mapping[str, Any], bundles: tuple[Bundle, ...]) -> NetworkSpec:
    """A network of the given bundles with the synapse, STDP, inhibition, drive and timing settings of the
    ``[network]`` table ``net`` (its "auto" settings resolved: :meth:`Layout.resolve`)."""
    return NetworkSpec(
        bundles,
        synapses=SynapseSpec(**net["synapses"]),
        stdp=StdpRule(**net["stdp"]),
        inhibition=InhibitionSpec(**net["inhibition"]),
        drive=DriveSpec(**net["drive"]),
        timing=TimingSpec(**net["timing"]),
    )


def layout_spec(cfg: Mapping[str, Any], layout: Layout, ranges: Ranges) -> NetworkSpec:
    """The network of ``layout`` over ``ranges``, its "auto" settings resolved for the layout."""
    net = cfg["network"]
    bundles = layout.bundles(ranges, neuron_from_table(net["input_neuron"]), neuron_from_table(net["output_neuron"]))
    return spec_from_config(layout.resolve(net), bundles)


def coded_dim(cfg: Mapping[str, Any], n_joints: int, task_dim: int) -> int:
    """How many task-velocity coordinates the xdot bundles code (``network.xdot_subspace``): all ``task_dim``
    ("full", the paper), as many as the arm has joints ("joints": the velocities it can reach at one posture span
    at most that many), or a given count; never more than ``task_dim``. ConfigError for a count above it, and for a
    ``network.xdot_basis = "regression"`` that would code other than ``n_joints``."""
    sub = cfg["network"]["xdot_subspace"]
    if sub == "full":
        dims = task_dim
    elif sub == "joints":
        dims = min(n_joints, task_dim)
    elif sub > task_dim:
        raise ConfigError(f"network.xdot_subspace = {sub} is more than the task's {task_dim} dimensions")
    else:
        dims = int(sub)
    if cfg["network"]["xdot_basis"] == "regression" and dims != n_joints:
        raise ConfigError(
            f'network.xdot_basis = "regression" codes one coordinate per joint ({n_joints}); network.xdot_subspace '
            f"= {sub!r} codes {dims} of the task's {task_dim}"
        )
    return dims


def differential_map_layout(cfg: Mapping[str, Any], n_joints: int, task_dim: int) -> Layout:
    """The configured layout for the inverse differential map of an arm with ``n_joints`` and ``task_dim`` (its xdot
    bundles code :func:`coded_dim` of them)."""
    return make_layout(cfg["network"], Task.differential_map(n_joints, coded_dim(cfg, n_joints, task_dim)))


def build_spec(cfg: Mapping[str, Any], ranges: Ranges, n_joints: int, task_dim: int) -> NetworkSpec:
    """The differential-map network for a validated config and the bundle ranges."""
    return layout_spec(cfg, differential_map_layout(cfg, n_joints, task_dim), ranges)
