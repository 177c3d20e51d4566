"""What every input layout shares: the task's variables, the output bundles and their decoding.

A *layout* says how a task's input variables become input bundles. The task of the paper is
the inverse differential map: scalar inputs theta_1..m, one velocity input xdot in R^n (the
map is linear in it) and scalar outputs theta_dot_1..m. The summation experiment is another
task (scalars n1, n2; output n_sum; no velocity). Outputs are always 1-D Gaussian bundles,
one per output variable, decoded by central-neuron voting. Layouts are descriptions: they
build :class:`~dmsnn.model.network.Bundle` objects and compute their coded values, and know
nothing of simulation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ...params import layout_values
from ..coding import PopulationCode
from ..network import Bundle, DriveSpec, NetworkSpec, Role, SynapseSpec
from ..neurons import NeuronModel
from ..stdp import StdpRule
from .product_encoder import ProductEncoder

# The settings whose default, "auto", each layout resolves to a value of its own (Layout.auto_values), by config
# key: the output bundles' size (Layout.output_size_of) and NetworkSpec fields (the part and field the key names)
AUTO_KEYS = (
    "network.neurons_per_bundle",
    "network.stdp.s",
    "network.drive.input_current",
    "network.drive.input_floor",
    "network.drive.rest_snap_mv",
    "network.synapses.incoming_budget",
    "network.synapses.outgoing_budget",
)

# The paper's bundle size (§III-B: 36 neurons a bundle, 216 for the 2-DOF arm): network.neurons_per_bundle = "auto"
# with the separate layout (its declaration, dmsnn.settings.Network, takes it from here)
PAPER_NEURONS_PER_BUNDLE = 36


def paper_values() -> dict[str, Any]:
    """The paper's layout's value of each setting of :data:`AUTO_KEYS`: the declared values of the spec's fields
    (:func:`dmsnn.params.layout_param`) and :data:`PAPER_NEURONS_PER_BUNDLE`."""
    parts = {"stdp": StdpRule, "drive": DriveSpec, "synapses": SynapseSpec}
    out: dict[str, Any] = {"network.neurons_per_bundle": PAPER_NEURONS_PER_BUNDLE}
    for part, cls in parts.items():
        out |= {f"network.{part}.{name}": value for name, value in layout_values(cls).items()}
    return out


def resolve_auto(net: Mapping[str, Any], values: Mapping[str, Any], keys: Iterable[str] = AUTO_KEYS) -> dict[str, Any]:
    """A copy of the ``[network]`` table with each of ``keys`` (of :data:`AUTO_KEYS`) that is ``"auto"`` set to its
    value in ``values``; a value the config sets is kept."""
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in net.items()}
    for key in keys:
        *parts, name = key.split(".")[1:]
        node = out[parts[0]] if parts else out
        if node[name] == "auto":
            node[name] = values[key]
    return out


Ranges = Mapping[str, list[float] | tuple[float, float]]
Encoder = Callable[[np.ndarray, np.ndarray], np.ndarray]


def theta_name(k: int) -> str:
    return f"theta{k + 1}"


def xdot_name(k: int) -> str:
    return f"xdot{k + 1}"


def thetadot_name(k: int) -> str:
    return f"thetadot{k + 1}"


def data_ranges(values: np.ndarray, margin: float = 0.0) -> list[tuple[float, float]]:
    """Per-column [min, max] of training data (the paper's choice), widened by ``margin`` of the span.

    A column with a single value gets the unit range centred on it (a code needs lo < hi).
    """
    lo, hi = values.min(axis=0), values.max(axis=0)
    flat = ~(hi > lo)
    lo, hi = np.where(flat, lo - 0.5, lo), np.where(flat, hi + 0.5, hi)
    span = hi - lo
    return [(float(a - margin * s), float(b + margin * s)) for a, b, s in zip(lo, hi, span)]


def range_code(ranges: Ranges, name: str, size: int, width_steps: float) -> PopulationCode:
    """A Gaussian code of ``size`` centres over the range of variable ``name``."""
    lo, hi = ranges[name]
    return PopulationCode(float(lo), float(hi), size, width_steps)


def scalar_bundles(
    names: tuple[str, ...], role: Role, ranges: Ranges, size: int, width_steps: float, neuron: NeuronModel
) -> tuple[Bundle, ...]:
    """One 1-D bundle per named variable, each coding its range."""
    return tuple(Bundle(name, role, (range_code(ranges, name, size, width_steps),), neuron) for name in names)


@dataclass(frozen=True)
class Task:
    """The variables of a mapping task: scalar inputs, an optional velocity input of ``velocity_dim``, scalar outputs.

    Velocity components are named ``xdot1..n`` (their ranges, where a layout codes them).
    """

    scalars: tuple[str, ...]
    outputs: tuple[str, ...]
    velocity_dim: int = 0

    @classmethod
    def differential_map(cls, n_joints: int, task_dim: int) -> Task:
        """The paper's task: theta_1..m and xdot (R^n) in, theta_dot_1..m out."""
        if n_joints < 1 or task_dim < 1:
            raise ValueError(f"a differential map needs >= 1 joint and >= 1 task dimension, got {n_joints}, {task_dim}")
        return cls(
            tuple(theta_name(k) for k in range(n_joints)), tuple(thetadot_name(k) for k in range(n_joints)), task_dim
        )

    @property
    def velocity_names(self) -> tuple[str, ...]:
        return tuple(xdot_name(k) for k in range(self.velocity_dim))


@dataclass(frozen=True)
class Layout(ABC):
    """An input layout for ``task``; outputs: ``output_size`` neurons per output, width in grid steps."""

    name: ClassVar[str]
    task: Task
    output_size: int
    output_width_steps: float

    # -- inputs: what each layout defines --------------------------------------------
    @abstractmethod
    def input_bundles(self, ranges: Ranges, neuron: NeuronModel) -> tuple[Bundle, ...]:
        """The input bundles, given the value range of every scalar (and velocity component)."""

    @abstractmethod
    def input_values(self, scalars: np.ndarray, velocity: np.ndarray | None) -> dict[str, np.ndarray]:
        """Bundle name → coded values for k samples: ``scalars`` (k, n_scalars), ``velocity`` (k, n) or None."""

    settings_key: ClassVar[str]  # the config table (or key) that holds the settings, for messages
    size_keys: ClassVar[tuple[str, ...]]  # the config keys that size the network (inputs and outputs), for messages

    @classmethod
    def settings(cls, net: Mapping[str, Any]) -> dict[str, Any]:
        """The layout's own constructor arguments from the ``[network]`` config table."""
        return dict(net[cls.name])

    @classmethod
    def auto_values(cls) -> dict[str, Any]:
        """The value each setting of :data:`AUTO_KEYS` has with this layout where the config leaves it ``"auto"``:
        the paper's (:func:`paper_values`) unless a layout has its own."""
        return paper_values()

    @classmethod
    def resolve(cls, net: Mapping[str, Any]) -> dict[str, Any]:
        """The ``[network]`` config table with every ``"auto"`` of :data:`AUTO_KEYS` resolved for this layout."""
        return resolve_auto(net, cls.auto_values())

    @classmethod
    def output_size_of(cls, net: Mapping[str, Any]) -> int:
        """Neurons per output bundle from the ``[network]`` config table: ``network.neurons_per_bundle``, "auto"
        resolved for this layout."""
        return int(resolve_auto(net, cls.auto_values(), ("network.neurons_per_bundle",))["neurons_per_bundle"])

    @classmethod
    @abstractmethod
    def n_input_neurons(cls, settings: Mapping[str, Any], task: Task) -> int:
        """Input neurons the layout will build from ``settings`` (checked before anything is allocated)."""

    def speed_gain(self, velocity: np.ndarray) -> np.ndarray | None:
        """Per-sample factor (k,) applied to training velocities and outputs alike (0 drops a sample); None = as
        recorded."""
        return None

    def training_edge_margin(self) -> float:
        """How far past each end of its range (a fraction of the range) a training posture's joint is drawn before
        it is clipped to the range; 0: uniform over the range, the paper's scheme."""
        return 0.0

    # Before a trial the network settles on the start posture and zero velocity (False), or on the
    # first command itself (True: a direction code has no zero-velocity input); in that case the
    # settling spikes are a readout of that command and enter the decoding window.
    settles_on_command: ClassVar[bool] = False

    def control_weight_scale(self) -> float:
        """Control-time multiplier of the learned weights (1: use them as learned)."""
        return 1.0

    def training_encoder(self, spec: NetworkSpec) -> ProductEncoder:
        """One sample's training input currents, what ``spec.input_currents`` gives bit for bit, from (scalars
        (n_scalars,), velocity (n,)): :class:`ProductEncoder`, built by passing column indices through
        ``input_values``, which only selects columns (online learning encodes its samples one at a time)."""
        n, dim = len(self.task.scalars), self.task.velocity_dim
        velocity = (n + np.arange(dim, dtype=float))[None, :] if dim else None
        index = self.input_values(np.arange(n, dtype=float)[None, :], velocity)
        return ProductEncoder.inputs(spec, {name: np.atleast_1d(cols[0]).astype(int) for name, cols in index.items()})

    def teacher_encoder(self, spec: NetworkSpec) -> ProductEncoder:
        """One sample's teaching currents, what ``spec.teacher_currents`` gives bit for bit, from the outputs'
        values (n_outputs,) (and None)."""
        columns = {name: np.array([k]) for k, name in enumerate(self.task.outputs)}
        return ProductEncoder(spec.outputs, columns, spec.drive.teacher_current)

    def encoder(self, spec: NetworkSpec) -> Encoder:
        """Fast control-time map (scalars (n_scalars,), velocity (n,)) → input currents (n_inputs,)."""

        def encode(scalars: np.ndarray, velocity: np.ndarray) -> np.ndarray:
            vals = self.input_values(scalars[None, :], velocity[None, :] if self.task.velocity_dim else None)
            return spec.input_currents(vals)[0]

        return encode

    # -- outputs: shared --------------------------------------------------------------
    def output_bundles(self, ranges: Ranges, neuron: NeuronModel) -> tuple[Bundle, ...]:
        """One 1-D Gaussian bundle per output variable over its range."""
        return scalar_bundles(self.task.outputs, "output", ranges, self.output_size, self.output_width_steps, neuron)

    def bundles(self, ranges: Ranges, input_neuron: NeuronModel, output_neuron: NeuronModel) -> tuple[Bundle, ...]:
        """Input bundles, then output bundles."""
        return self.input_bundles(ranges, input_neuron) + self.output_bundles(ranges, output_neuron)

    def output_values(self, outputs: np.ndarray) -> dict[str, np.ndarray]:
        """Output bundle name → taught values, from ``outputs`` (k, n_outputs)."""
        return {name: outputs[:, k] for k, name in enumerate(self.task.outputs)}

    def values(self, scalars: np.ndarray, velocity: np.ndarray | None, outputs: np.ndarray) -> dict[str, np.ndarray]:
        """Every bundle's values for k training samples (inputs and taught outputs)."""
        return {**self.input_values(scalars, velocity), **self.output_values(outputs)}


class VotingDecoder:
    """Central-neuron voting per output bundle, vectorised: spike counts (n_outputs,) → values; silent → 0."""

    def __init__(self, spec: NetworkSpec) -> None:
        self.centers = np.concatenate([b.codes[0].centers for b in spec.outputs])
        self.starts = np.cumsum([0] + [b.size for b in spec.outputs[:-1]])

    def __call__(self, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(decoded value per output bundle, which bundles were silent)."""
        total = np.add.reduceat(counts, self.starts)
        vote = np.add.reduceat(counts * self.centers, self.starts)
        silent = total == 0
        return np.where(silent, 0.0, vote / np.where(silent, 1, total)), silent
