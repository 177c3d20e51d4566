"""A conjunctive input layout: neurons tuned jointly to several joints and the direction of motion.

Each input bundle is a product code over a group of ``joints_per_neuron`` scalar inputs (a
Gaussian grid of ``grid`` centres per axis) and, when the task has a velocity input, its
direction (a :class:`~dmsnn.model.coding.DirectionCode` of ``directions`` centres); there is
one bundle for every such group of joints (all of them by default: one full grid). A neuron
fires only on the coincidence of its preferred posture and direction, as a cerebellar
granule cell does on its mossy-fibre inputs (Marr–Albus; Albus's CMAC), so the one plastic
layer can learn a theta-dependent map, which the separate layout cannot. Everything comes
from the task's dimensions and the config: no feature of a particular arm.

The velocity's size is not coded: the differential map is linear in it, so training samples
are brought to the median speed (theta_dot scaled with them, :meth:`speed_gain`) and the
controller scales the decoded command back, as it already does for the separate layout.

The layout owns the drive and plasticity scale that fit its input statistics: the input
current, the STDP amplitude ``s``, a per-input cap on the outgoing weights instead of the
per-output budget, and a control-time weight scale (docs/layouts.md says why each is needed).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from itertools import combinations
from math import comb
from typing import Any, ClassVar

import numpy as np

from ..coding import DirectionCode
from ..network import Bundle, NetworkSpec
from ..neuron import IzhikevichParams
from .base import Layout, Ranges, Task, range_code


def _order(joints_per_neuron: int, n_scalars: int) -> int:
    """How many scalars each bundle conjoins: ``joints_per_neuron``, or all of them for 0."""
    if not 0 <= joints_per_neuron <= n_scalars:
        raise ValueError(
            f"network.conjunctive.joints_per_neuron must be in [0, {n_scalars}] (0 = all), got {joints_per_neuron}"
        )
    return joints_per_neuron or n_scalars


@dataclass(frozen=True)
class ConjunctiveLayout(Layout):
    """Product-code bundles over every group of ``joints_per_neuron`` scalars (0 = all) × the velocity direction."""

    name: ClassVar[str] = "conjunctive"
    settings_key: ClassVar[str] = "network.conjunctive"
    settles_on_command: ClassVar[bool] = True
    joints_per_neuron: int = 0
    grid: int = 8
    width_steps: float = 0.75
    directions: int = 16
    direction_width_steps: float = 0.75
    s: float | None = 0.02  # None: keep the network's own STDP amplitude and budgets
    outgoing_budget: float | None = 24.0
    input_current: float | None = 12.0
    weight_scale: float = 3.0
    min_speed_fraction: float = 0.5

    def __post_init__(self) -> None:
        _order(self.joints_per_neuron, len(self.task.scalars))

    def groups(self) -> list[tuple[int, ...]]:
        """Indices of the scalars each bundle conjoins."""
        n = len(self.task.scalars)
        return list(combinations(range(n), _order(self.joints_per_neuron, n)))

    def _bundle_name(self, group: tuple[int, ...]) -> str:
        return "_".join([self.task.scalars[i] for i in group] + (["dir"] if self.task.velocity_dim else []))

    def input_bundles(self, ranges: Ranges, neuron: IzhikevichParams) -> tuple[Bundle, ...]:
        direction = (
            (DirectionCode(self.task.velocity_dim, self.directions, self.direction_width_steps),)
            if self.task.velocity_dim
            else ()
        )
        bundles = []
        for group in self.groups():
            axes = tuple(range_code(ranges, self.task.scalars[i], self.grid, self.width_steps) for i in group)
            bundles.append(Bundle(self._bundle_name(group), "input", axes + direction, neuron))
        return tuple(bundles)

    def input_values(self, scalars: np.ndarray, velocity: np.ndarray | None) -> dict[str, np.ndarray]:
        out = {}
        for group in self.groups():
            cols = scalars[:, list(group)]
            out[self._bundle_name(group)] = cols if velocity is None else np.concatenate([cols, velocity], axis=1)
        return out

    @classmethod
    def n_input_neurons(cls, settings: Mapping[str, Any], task: Task) -> int:
        k = _order(int(settings["joints_per_neuron"]), len(task.scalars))
        per_bundle = int(settings["grid"]) ** k * (int(settings["directions"]) if task.velocity_dim else 1)
        return comb(len(task.scalars), k) * per_bundle

    def speed_gain(self, velocity: np.ndarray) -> np.ndarray:
        """Bring every training pair to the median speed (the outputs scale alike: the map is linear in the velocity).

        Pairs slower than ``min_speed_fraction`` of the median get 0 (dropped): their direction
        is mostly sensor noise, and scaling them up would amplify it.
        """
        speed = np.linalg.norm(velocity, axis=1)
        ref = float(np.median(speed))
        keep = speed >= self.min_speed_fraction * ref
        if not ref > 0 or keep.sum() < 2:
            raise ValueError("the conjunctive layout needs training velocities that are not all (near) zero")
        return np.where(keep, ref / np.where(keep, speed, 1.0), 0.0)

    def adjust(self, spec: NetworkSpec) -> NetworkSpec:
        if self.s is not None:
            spec = replace(spec, stdp=replace(spec.stdp, s=self.s))
        if self.input_current is not None:
            spec = replace(spec, drive=replace(spec.drive, input_current=self.input_current))
        if self.outgoing_budget is not None:
            spec = replace(
                spec, synapses=replace(spec.synapses, incoming_budget=None, outgoing_budget=self.outgoing_budget)
            )
        return spec

    def control_weight_scale(self) -> float:
        return self.weight_scale
