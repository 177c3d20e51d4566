"""The network *description*: bundles, synapses, plasticity, inhibition and drive.

A :class:`NetworkSpec` is inert data, validated on construction; it knows nothing of how
it is simulated (see :mod:`dmsnn.engine`). Neurons are numbered inputs first, in bundle
order, then outputs.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np

from ..params import choice, layout_param, number, optional, param
from .coding import CentresCode, DirectionCode, PopulationCode
from .inhibition import lateral_inhibition
from .neurons import NeuronModel
from .stdp import StdpRule

Role = Literal["input", "output"]
INPUT_CURRENT = number(0.0, 1000.0)
INPUT_FLOOR = number(0.0, 0.5)  # a fraction of the peak input current (docs/engine.md)
BUDGET = number(0.0, 1e9, lo_open=True)
REST_SNAP = number(0.0, 1.0, lo_open=True)  # mV (docs/engine.md)


Code = PopulationCode | DirectionCode | CentresCode


@dataclass(frozen=True)
class Bundle:
    """A population of neurons coding one variable, or a product code over several.

    With several ``codes`` the bundle holds ``prod(code.size)`` neurons whose activation
    is the product of the per-code activations (the joint layout of paper §III-A, and the
    conjunctive layout). A sample of the bundle has ``sum(code.n_values)`` columns, read by
    the codes in order (a scalar code reads one, a direction code its dimension).
    """

    name: str
    role: Role
    codes: tuple[Code, ...]
    neuron: NeuronModel

    @cached_property
    def size(self) -> int:
        return int(np.prod([c.size for c in self.codes]))

    @cached_property
    def n_values(self) -> int:
        return sum(c.n_values for c in self.codes)

    def encode(self, values: np.ndarray | float) -> np.ndarray:
        """Activation in [0, 1] of every neuron for one sample of ``n_values`` values, shape (size,)."""
        vals = np.atleast_1d(np.asarray(values, dtype=float))
        if vals.shape != (self.n_values,):
            raise ValueError(f"bundle {self.name!r} expects {self.n_values} value(s), got {vals.shape}")
        return self.encode_batch(vals[None, :])[0]

    def encode_batch(self, values: np.ndarray, memo: dict[Any, np.ndarray] | None = None) -> np.ndarray:
        """Activations for k samples: ``values`` (k,) for a one-value bundle or (k, n_values); returns (k, size).

        ``memo``: activations of (code, values) already computed in this batch, shared by the bundles of one
        :meth:`NetworkSpec.input_currents` call (the conjunctive layout crosses one direction code with every
        posture code: it is computed once, not once per bundle; the same numbers either way)."""
        vals = np.atleast_1d(np.asarray(values, dtype=float))
        vals = vals.reshape(vals.shape[0], -1)
        if vals.shape[1] != self.n_values:
            raise ValueError(f"bundle {self.name!r} expects {self.n_values} value(s) per sample, got {vals.shape[1]}")
        act = np.ones((len(vals), 1))
        col = 0
        for code in self.codes:
            part = vals[:, col] if code.n_values == 1 else vals[:, col : col + code.n_values]
            key = (code, part.shape, part.tobytes())
            code_act = memo.get(key) if memo is not None else None
            if code_act is None:
                code_act = code.encode(part)
                if memo is not None:
                    memo[key] = code_act
            act = (act[:, :, None] * code_act[:, None, :]).reshape(len(vals), -1)
            col += code.n_values
        return act

    def decode(self, counts: np.ndarray) -> float:
        """Central-neuron voting over spike counts (1-D scalar bundles only); NaN when silent."""
        if len(self.codes) != 1 or not isinstance(self.codes[0], PopulationCode):
            raise ValueError(
                f"bundle {self.name!r} is a product or direction code; decoding is defined for 1-D bundles"
            )
        return self.codes[0].decode(counts)


@dataclass(frozen=True)
class SynapseSpec:
    """Plastic input→output synapses: one excitatory and one inhibitory per pair.

    Weights are the current (model units) that one presynaptic spike injects into the
    postsynaptic neuron during the next time step (a 1-step current pulse; the paper,
    run on NeMo, leaves the synapse model implicit). ``inhibitory_update="same"`` adds
    the same STDP change to both synapses of a pair (as NeMo does for every plastic
    synapse), ``"opposite"`` subtracts it from the inhibitory one.
    ``incoming_budget`` (None = off) rescales each output neuron's incoming weights after
    every update so that sum |w| does not exceed it; this is **not** in the paper and is
    needed for learning to stay stable past ~3000 iterations (docs/model.md).
    ``outgoing_budget`` (None = off) does the same per input neuron over its outgoing
    weights, after each update in which it spiked: the bound that keeps a large
    conjunctive input layer stable (docs/layouts.md).
    """

    c_e: float = param(4.0, number(0.0, 1000.0, lo_open=True), "", "C_E: upper bound of excitatory weights", True)
    c_i: float = param(-4.0, number(-1000.0, 0.0), "", "C_I: lower bound of inhibitory weights", True)
    initial_e: float = param(0.0, number(0.0, 1000.0), "", "excitatory weights before training")
    initial_i: float = param(0.0, number(-1000.0, 0.0), "", "inhibitory weights before training")
    inhibitory_update: Literal["same", "opposite"] = param(
        "same",
        choice("same", "opposite"),
        "",
        "the inhibitory synapse of a pair gets the same STDP change (NeMo) or its opposite",
    )
    incoming_budget: float | None = layout_param(
        128.0, optional(BUDGET), "", "per-output cap on sum |w| (not in the paper)"
    )
    outgoing_budget: float | None = layout_param(
        False, optional(BUDGET), "", "per-input cap on sum |w| (not in the paper)"
    )


@dataclass(frozen=True)
class InhibitionSpec:
    """Lateral inhibition inside each output bundle (paper eq. 3), scaled by ``gain``."""

    sigma_n: float = param(0.1, number(0.0, 10.0, lo_open=True), "", "width sigma_n as a fraction of the bundle size")
    gain: float = param(3.0, number(0.0, 1000.0), "", "scale of the inhibition (the paper gives none)")


def floored(currents: np.ndarray, activations: np.ndarray, floor: float) -> np.ndarray:
    """``currents`` where the tuning ``activations`` (peak 1) reach ``floor``, else exactly 0."""
    return np.where(activations >= floor, currents, 0.0) if floor > 0 else currents


@dataclass(frozen=True)
class DriveSpec:
    """External currents, each as a multiple of the receiving neuron's I*.

    ``input_current``: peak current of an input neuron (times alpha_i); ``teacher_current``:
    peak current on output neurons during training; ``output_bias``: tonic current on
    output neurons at control time only (below their bifurcation current, so they fire
    only when the input synapses push them over). ``input_floor``: an input current below this fraction of
    its peak is 0 (not in the paper: a Gaussian tuning curve is never 0, and an input at rest with no current
    stays at rest bit for bit, so the engine skips it; docs/engine.md). ``rest_snap_mv`` (None = off): after
    each step, an input with no current whose v and u are both within this of its resting state is set to it
    (not in the paper: a decaying input takes hundreds of steps to reach rest to the last bit, and until then
    the engine integrates it; every backend applies it after the reset; docs/engine.md).
    """

    input_current: float = layout_param(4.0, INPUT_CURRENT, "x I*", "peak input current, of the input neuron's I*")
    teacher_current: float = param(
        4.0, number(0.0, 1000.0), "x I*", "peak teaching current in training, of the output neuron's I*"
    )
    output_bias: float = param(
        0.75, number(0.0, 10.0), "x I*", "control-time tonic current of the outputs, of their I*"
    )
    input_floor: float = layout_param(
        0.0, INPUT_FLOOR, "", "input currents below this fraction of their peak are 0 (docs/engine.md)"
    )
    rest_snap_mv: float | None = layout_param(
        None,
        optional(REST_SNAP),
        "mV",
        "an input with no current within this of rest in v and u is set to rest (docs/engine.md)",
    )


@dataclass(frozen=True)
class TimingSpec:
    """Simulation clock: ``dt_ms`` per step, ``substeps`` Euler sub-steps for v, ``iteration_ms`` per training
    sample."""

    dt_ms: float = param(1.0, number(0.01, 10.0), "ms", "simulation time step")
    substeps: int = param(4, number(1, 100, integer=True), "", "Euler sub-steps of v per time step (NeMo)")
    iteration_ms: float = param(80.0, number(1.0, 10000.0), "ms", "simulated time per training sample", paper=True)

    @property
    def steps_per_iteration(self) -> int:
        return int(round(self.iteration_ms / self.dt_ms))


@dataclass(frozen=True)
class NetworkSpec:
    """Complete description of a two-layer DMSNN."""

    bundles: tuple[Bundle, ...]
    synapses: SynapseSpec = field(default_factory=SynapseSpec)
    stdp: StdpRule = field(default_factory=StdpRule)
    inhibition: InhibitionSpec = field(default_factory=InhibitionSpec)
    drive: DriveSpec = field(default_factory=DriveSpec)
    timing: TimingSpec = field(default_factory=TimingSpec)

    def __post_init__(self) -> None:
        names = [b.name for b in self.bundles]
        if len(set(names)) != len(names):
            raise ValueError(f"bundle names must be unique, got {names}")
        if not self.inputs or not self.outputs:
            raise ValueError("a network needs at least one input and one output bundle")

    @cached_property
    def inputs(self) -> tuple[Bundle, ...]:
        return tuple(b for b in self.bundles if b.role == "input")

    @cached_property
    def outputs(self) -> tuple[Bundle, ...]:
        return tuple(b for b in self.bundles if b.role == "output")

    @cached_property
    def n_inputs(self) -> int:
        return sum(b.size for b in self.inputs)

    @cached_property
    def n_outputs(self) -> int:
        return sum(b.size for b in self.outputs)

    @property
    def n_neurons(self) -> int:
        return self.n_inputs + self.n_outputs

    @cached_property
    def slices(self) -> dict[str, slice]:
        """Global neuron index range of each bundle (inputs first)."""
        out: dict[str, slice] = {}
        start = 0
        for b in self.inputs + self.outputs:
            out[b.name] = slice(start, start + b.size)
            start += b.size
        return out

    def bundle(self, name: str) -> Bundle:
        for b in self.bundles:
            if b.name == name:
                return b
        raise KeyError(f"no bundle named {name!r}; have {[b.name for b in self.bundles]}")

    def neuron_params(self) -> np.ndarray:
        """Per-neuron kernel numbers: the model's four (:meth:`NeuronModel.kernel_params`; (a, b, c, d) for
        Izhikevich) and its spike threshold (mV), shape (n_neurons, 5)."""
        bundles = self.inputs + self.outputs
        rows = [np.tile([*b.neuron.kernel_params(), b.neuron.spike_threshold], (b.size, 1)) for b in bundles]
        return np.vstack(rows)

    def population_model(self, role: str) -> str:
        """The one neuron model of the inputs (``role`` "input") or of the outputs ("output"); the engines
        integrate each population with one model."""
        bundles = self.inputs if role == "input" else self.outputs
        models = {b.neuron.model for b in bundles}
        if len(models) != 1:
            raise ValueError(f"the {role} bundles must share one neuron model, got {sorted(models)}")
        return models.pop()

    def lateral_matrix(self) -> np.ndarray:
        """Block-diagonal lateral inhibition over the output neurons, shape (n_outputs, n_outputs)."""
        lat = np.zeros((self.n_outputs, self.n_outputs))
        start = 0
        for b in self.outputs:
            lat[start : start + b.size, start : start + b.size] = lateral_inhibition(
                b.size, self.inhibition.sigma_n, self.inhibition.gain
            )
            start += b.size
        return lat

    def input_currents(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """External current of every input neuron for k samples, shape (k, n_inputs).

        ``values[name]`` holds the k values of each input bundle ((k,) or (k, n_codes)).
        """
        return self._currents(self.inputs, values, self.drive.input_current, self.drive.input_floor)

    def teacher_currents(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """Teaching current of every output neuron (training phase) for k samples, shape (k, n_outputs)."""
        return self._currents(self.outputs, values, self.drive.teacher_current)

    @staticmethod
    def _currents(
        bundles: tuple[Bundle, ...], values: Mapping[str, np.ndarray], scale: float, floor: float = 0.0
    ) -> np.ndarray:
        missing = [b.name for b in bundles if b.name not in values]
        if missing:
            raise KeyError(f"no values for bundle(s) {missing}")
        memo: dict[Any, np.ndarray] = {}
        acts = [(b.encode_batch(values[b.name], memo), scale * b.neuron.bifurcation_current) for b in bundles]
        return np.concatenate([floored(peak * act, act, floor) for act, peak in acts], axis=1)

    def bias_currents(self) -> np.ndarray:
        """Tonic control-time current of every output neuron, shape (n_outputs,)."""
        return np.concatenate(
            [np.full(b.size, self.drive.output_bias * b.neuron.bifurcation_current) for b in self.outputs]
        )
