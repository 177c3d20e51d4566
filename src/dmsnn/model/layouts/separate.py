"""The paper's layout (§II-A): one 1-D Gaussian bundle per input variable.

theta_1..m and each velocity component xdot_1..n get a bundle of ``neurons_per_bundle``
neurons each (36 → 216 neurons with the outputs for the 2-DOF arm). With one plastic layer
the output is then additive over bundles, so the map it can learn is theta-independent
(docs/model.md, "A structural limit").
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..network import Bundle, NetworkSpec, floored
from ..neurons import NeuronModel
from .base import Encoder, Layout, Ranges, Task, scalar_bundles


@dataclass(frozen=True)
class SeparateLayout(Layout):
    """Separate 1-D bundles of ``neurons_per_bundle`` neurons, width ``width_steps`` grid steps."""

    name: ClassVar[str] = "separate"
    settings_key: ClassVar[str] = "network.neurons_per_bundle"
    size_keys: ClassVar[tuple[str, ...]] = ("network.neurons_per_bundle",)
    neurons_per_bundle: int  # network.neurons_per_bundle
    width_steps: float  # network.tuning_width_steps

    @classmethod
    def settings(cls, net: Mapping[str, Any]) -> dict[str, Any]:
        """The paper's layout uses the general bundle size ("auto": the paper's 36) and width."""
        return {"neurons_per_bundle": cls.output_size_of(net), "width_steps": net["tuning_width_steps"]}

    def _names(self) -> tuple[str, ...]:
        return self.task.scalars + self.task.velocity_names

    def input_bundles(self, ranges: Ranges, neuron: NeuronModel) -> tuple[Bundle, ...]:
        return scalar_bundles(self._names(), "input", ranges, self.neurons_per_bundle, self.width_steps, neuron)

    def input_values(self, scalars: np.ndarray, velocity: np.ndarray | None) -> dict[str, np.ndarray]:
        cols = scalars if velocity is None else np.concatenate([scalars, velocity], axis=1)
        return {name: cols[:, k] for k, name in enumerate(self._names())}

    @classmethod
    def n_input_neurons(cls, settings: Mapping[str, Any], task: Task) -> int:
        return (len(task.scalars) + task.velocity_dim) * int(settings["neurons_per_bundle"])

    def encoder(self, spec: NetworkSpec) -> Encoder:
        return InputEncoder(spec)


class InputEncoder:
    """All 1-D input bundles in one vector expression: one exp over the input neurons per control step.

    Equivalent to ``spec.input_currents`` for 1-D bundles; centres, widths and scales are
    precomputed. Called with the scalars and the velocity (in ``spec.inputs`` order).
    """

    def __init__(self, spec: NetworkSpec) -> None:
        codes = [b.codes[0] for b in spec.inputs]
        sizes = [c.size for c in codes]
        self._var = np.repeat(np.arange(len(codes)), sizes)
        self._centers = np.concatenate([c.centers for c in codes])
        self._inv2s2 = np.repeat([1.0 / (2.0 * c.sigma**2) for c in codes], sizes)
        self._scale = np.repeat([spec.drive.input_current * b.neuron.bifurcation_current for b in spec.inputs], sizes)
        self._lo = np.array([c.lo for c in codes])
        self._hi = np.array([c.hi for c in codes])
        self._floor = spec.drive.input_floor

    def __call__(self, scalars: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        x = np.clip(np.concatenate([scalars, velocity]), self._lo, self._hi)[self._var]
        act = np.exp(-((x - self._centers) ** 2) * self._inv2s2)
        return floored(self._scale * act, act, self._floor)
