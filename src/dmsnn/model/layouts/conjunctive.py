"""A conjunctive input layout: neurons tuned jointly to several joints and the direction of motion.

Each input bundle is a product code over a group of ``joints_per_neuron`` scalar inputs and,
when the task has a velocity input, its direction (a :class:`~dmsnn.model.coding.DirectionCode`
of ``directions`` centres); there is one bundle for every such group of joints (all of them by
default). The joints get a Gaussian grid of ``grid`` centres per axis while the layer fits in
``max_input_neurons``; beyond it (or with ``posture_code = "centres"``) a
:class:`~dmsnn.model.coding.CentresCode` of ``max_input_neurons / directions`` centres spread
evenly over the joint box, each joint scaled by ``joint_scales`` (docs/layouts.md). A neuron
fires only on the coincidence of its preferred posture and direction, as a cerebellar
granule cell does on its mossy-fibre inputs (Marr–Albus; Albus's CMAC), so the one plastic
layer can learn a theta-dependent map, which the separate layout cannot. Everything comes
from the task's dimensions and the config: no feature of a particular arm.

The velocity's size is not coded: the differential map is linear in it, so training samples
are brought to the median speed (theta_dot scaled with them, :meth:`speed_gain`) and the
controller scales the decoded command back, as it already does for the separate layout.

The network's drive and plasticity settings left at ``"auto"`` get the values that fit this
layout's input statistics (:data:`AUTO_VALUES`: the input current, the STDP amplitude ``s``, a
per-input cap on the outgoing weights instead of the per-output budget, ...; a value the config
sets is used as given), and the learned weights a control-time scale (docs/layouts.md says why
each is needed).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from itertools import combinations
from math import comb
from typing import Any, ClassVar, NamedTuple

import numpy as np

from ...params import auto_or, choice, number, number_or_choice, param, scales_or_choice
from ..coding import CentresCode, DirectionCode
from ..network import Bundle, Code, NetworkSpec
from ..neurons import NeuronModel
from .base import Layout, Ranges, Task, range_code
from .product_encoder import ProductEncoder

POSTURE_CODES = ("auto", "grid", "centres")
WIDTH = number(0.0, 100.0, lo_open=True)
# The settings of the network this layout resolves "auto" to (dmsnn.model.layouts.base.AUTO_KEYS): 68 outputs a
# bundle, the STDP amplitude, input current and floor and the rest snap that fit its input statistics, and a per-input
# cap on the outgoing weights instead of the per-output budget (docs/layouts.md says why each is needed)
AUTO_VALUES = {
    "network.neurons_per_bundle": 68,
    "network.stdp.s": 0.02,
    "network.drive.input_current": 12.0,
    "network.drive.input_floor": 0.05,
    "network.drive.rest_snap_mv": 0.001,
    "network.synapses.incoming_budget": None,
    "network.synapses.outgoing_budget": 24.0,
}
# weight_scale = "auto": the control-time multiplier of each posture code
AUTO_WEIGHT_SCALES = {"grid": 3.0, "centres": 64.0}
# directions = "auto": preferred directions by the velocity's dimension. 16 on the circle (the 2-D tasks' figures);
# 32 on the sphere, where 16 leave 0.89 rad between neighbours (docs/layouts.md: 32 is what the 3-D arms measured)
AUTO_DIRECTIONS = {1: 2, 2: 16, 3: 32}


def n_directions(directions: int | str, velocity_dim: int) -> int:
    """The direction cells of ``network.conjunctive.directions`` for a velocity of ``velocity_dim``."""
    if directions != "auto":
        return int(directions)
    if velocity_dim not in AUTO_DIRECTIONS:
        raise ValueError(
            f"network.conjunctive.directions = 'auto' covers velocities of {sorted(AUTO_DIRECTIONS)} dimensions, "
            f"not {velocity_dim}: give a number"
        )
    return AUTO_DIRECTIONS[velocity_dim]


def _order(joints_per_neuron: int, n_scalars: int) -> int:
    """How many scalars each bundle conjoins: ``joints_per_neuron``, or all of them for 0."""
    if not 0 <= joints_per_neuron <= n_scalars:
        raise ValueError(
            f"network.conjunctive.joints_per_neuron must be in [0, {n_scalars}] (0 = all), got {joints_per_neuron}"
        )
    return joints_per_neuron or n_scalars


class PostureSize(NamedTuple):
    """The posture code in use (``grid`` or ``centres``), its cells per bundle, the bundles, and the direction
    cells crossed with each posture cell (1 without a velocity input)."""

    code: str
    cells: int
    bundles: int
    per_cell: int

    @property
    def n_inputs(self) -> int:
        return self.bundles * self.cells * self.per_cell


def _posture_size(settings: Mapping[str, Any], task: Task) -> PostureSize:
    """The product grid, or centres sized by the budget (``max_input_neurons``)."""
    n = len(task.scalars)
    k = _order(int(settings["joints_per_neuron"]), n)
    n_bundles = comb(n, k)
    per_cell = n_directions(settings["directions"], task.velocity_dim) if task.velocity_dim else 1
    grid_cells = int(settings["grid"]) ** k
    code = settings["posture_code"]
    if code not in POSTURE_CODES:
        raise ValueError(f"network.conjunctive.posture_code must be one of {list(POSTURE_CODES)}, got {code!r}")
    budget = int(settings["max_input_neurons"])
    if code == "grid" or (code == "auto" and n_bundles * grid_cells * per_cell <= budget):
        return PostureSize("grid", grid_cells, n_bundles, per_cell)
    cells = budget // (n_bundles * per_cell)
    if cells < 2:
        raise ValueError(
            f"network.conjunctive.max_input_neurons = {budget} leaves fewer than 2 posture centres for each of "
            f"{n_bundles} bundle(s) x {per_cell} directions; raise it to at least {2 * n_bundles * per_cell}"
        )
    return PostureSize("centres", cells, n_bundles, per_cell)


@dataclass(frozen=True)
class ConjunctiveLayout(Layout):
    """Product-code bundles over every group of ``joints_per_neuron`` scalars (0 = all) × the velocity direction."""

    name: ClassVar[str] = "conjunctive"
    settings_key: ClassVar[str] = "network.conjunctive"
    size_keys: ClassVar[tuple[str, ...]] = (
        "network.conjunctive.max_input_neurons",
        "network.conjunctive.grid",
        "network.conjunctive.directions",
        "network.neurons_per_bundle",
    )
    settles_on_command: ClassVar[bool] = True
    joints_per_neuron: int = param(
        0, number(0, 64, integer=True), "", "joints each input neuron conjoins with the direction (0 = all)"
    )
    grid: int = param(8, number(2, 256, integer=True), "", "centres per joint axis (grid code)")
    width_steps: float = param(0.75, WIDTH, "grid steps", "joint tuning sigma")
    directions: int | str = param(
        "auto",
        number_or_choice(2, 4096, "auto", integer=True),
        "",
        'preferred directions of xdot (circle for 2-D tasks, sphere for 3-D); "auto": 16 for 2-D, 32 for 3-D',
    )
    direction_width_steps: float = param(0.75, WIDTH, "mean spacings", "angular tuning sigma of the directions")
    weight_scale: float | str = param(
        "auto",
        auto_or(WIDTH),
        "",
        f'control-time multiplier of the learned weights; "auto": {AUTO_WEIGHT_SCALES["grid"]:g} with the grid '
        f"code, {AUTO_WEIGHT_SCALES['centres']:g} with the centres code (its narrower fields drive fewer inputs per "
        "stimulus)",
    )
    min_speed_fraction: float = param(
        0.5, number(0.0, 1.0), "", "training samples slower than this x the median speed are dropped"
    )
    posture_code: str = param(
        "auto",
        choice(*POSTURE_CODES),
        "",
        '"grid": grid^joints product; "centres": max_input_neurons / directions centres over the joint box; '
        '"auto": the grid while it fits',
    )
    max_input_neurons: int = param(
        19500, number(2, 1_000_000, integer=True), "", "budget of input neurons (auto picks the grid below it)"
    )
    centres_width: float = param(0.7, WIDTH, "mean nearest-centre distances", "centres code: Gaussian sigma")
    joint_scales: str | tuple[float, ...] | list[float] = param(
        "data",
        scales_or_choice("data", "equal"),
        "",
        'centres code: how much each joint counts in its distance; "data": from the training samples (recorded in '
        'the model), "equal", or a list',
    )
    centres_margin: float = param(
        0.15, number(0.0, 1.0), "", "centres code: the joint box widened by this fraction of each range at both ends"
    )
    edge_margin: float = param(
        0.2,
        number(0.0, 1.0),
        "",
        "centres code: training postures drawn over each range widened by this fraction, then clipped to it",
    )

    def __post_init__(self) -> None:
        _posture_size(self._settings(), self.task)
        if not isinstance(self.joint_scales, str) and len(self.joint_scales) != len(self.task.scalars):
            raise ValueError(
                f"network.conjunctive.joint_scales must hold {len(self.task.scalars)} numbers (one per joint), "
                f"got {list(self.joint_scales)}"
            )

    def _scales(self, group: tuple[int, ...]) -> tuple[float, ...] | None:
        """The centres code's scale of each joint of ``group``: None (equal) unless ``joint_scales`` holds numbers
        (training resolves ``"data"`` into them: :func:`dmsnn.training.posture_metric.resolve_joint_scales`)."""
        if isinstance(self.joint_scales, str):
            return None
        sub = tuple(float(self.joint_scales[i]) for i in group)
        return sub if max(sub) > 0 else None

    def _settings(self) -> dict[str, Any]:
        keys = ("joints_per_neuron", "grid", "directions", "posture_code", "max_input_neurons")
        return {k: getattr(self, k) for k in keys}

    @property
    def n_directions(self) -> int:
        """The direction cells crossed with each posture cell (``directions``, "auto" resolved)."""
        return n_directions(self.directions, self.task.velocity_dim)

    @property
    def posture(self) -> tuple[str, int]:
        """(the posture code in use, ``grid`` or ``centres``; its cells per bundle)."""
        size = _posture_size(self._settings(), self.task)
        return size.code, size.cells

    def groups(self) -> list[tuple[int, ...]]:
        """Indices of the scalars each bundle conjoins."""
        n = len(self.task.scalars)
        return list(combinations(range(n), _order(self.joints_per_neuron, n)))

    def _bundle_name(self, group: tuple[int, ...]) -> str:
        return "_".join([self.task.scalars[i] for i in group] + (["dir"] if self.task.velocity_dim else []))

    def input_bundles(self, ranges: Ranges, neuron: NeuronModel) -> tuple[Bundle, ...]:
        direction = (
            (DirectionCode(self.task.velocity_dim, self.n_directions, self.direction_width_steps),)
            if self.task.velocity_dim
            else ()
        )
        code, cells = self.posture
        bundles = []
        for group in self.groups():
            names = [self.task.scalars[i] for i in group]
            if code == "grid":
                axes: tuple[Code, ...] = tuple(range_code(ranges, name, self.grid, self.width_steps) for name in names)
            else:
                lo = tuple(float(ranges[name][0]) for name in names)
                hi = tuple(float(ranges[name][1]) for name in names)
                axes = (CentresCode(lo, hi, cells, self.centres_width, self._scales(group), self.centres_margin),)
            bundles.append(Bundle(self._bundle_name(group), "input", axes + direction, neuron))
        return tuple(bundles)

    def encoder(self, spec: NetworkSpec) -> ProductEncoder:
        """The training encoder (:meth:`Layout.training_encoder`): it is as fast as any other for products."""
        return self.training_encoder(spec)

    def input_values(self, scalars: np.ndarray, velocity: np.ndarray | None) -> dict[str, np.ndarray]:
        out = {}
        for group in self.groups():
            cols = scalars[:, list(group)]
            out[self._bundle_name(group)] = cols if velocity is None else np.concatenate([cols, velocity], axis=1)
        return out

    @classmethod
    def n_input_neurons(cls, settings: Mapping[str, Any], task: Task) -> int:
        return _posture_size(settings, task).n_inputs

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

    @classmethod
    def auto_values(cls) -> dict[str, Any]:
        """:data:`AUTO_VALUES` (docs/layouts.md says why each differs from the paper's)."""
        return dict(AUTO_VALUES)

    def training_edge_margin(self) -> float:
        """``edge_margin`` with the centres code, else 0 (the product grid has centres on the range's ends)."""
        return self.edge_margin if self.posture[0] == "centres" else 0.0

    def control_weight_scale(self) -> float:
        """``weight_scale``, "auto" resolved by the posture code in use (:data:`AUTO_WEIGHT_SCALES`)."""
        return float(AUTO_WEIGHT_SCALES[self.posture[0]] if self.weight_scale == "auto" else self.weight_scale)
