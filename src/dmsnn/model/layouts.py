"""Standard bundle layouts built from data: the paper's differential-map network (§II-A)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .coding import PopulationCode
from .network import Bundle
from .neuron import IzhikevichParams


def theta_name(k: int) -> str:
    return f"theta{k + 1}"


def xdot_name(k: int) -> str:
    return f"xdot{k + 1}"


def thetadot_name(k: int) -> str:
    return f"thetadot{k + 1}"


def differential_map_bundles(
    theta_ranges: Sequence[tuple[float, float]],
    xdot_ranges: Sequence[tuple[float, float]],
    thetadot_ranges: Sequence[tuple[float, float]],
    neurons_per_bundle: int,
    width_steps: float,
    input_neuron: IzhikevichParams,
    output_neuron: IzhikevichParams,
) -> tuple[Bundle, ...]:
    """The paper's n + 2m separate 1-D bundles: theta_1..m and xdot_1..n in, theta_dot_1..m out."""

    def make(name: str, role: str, rng: tuple[float, float], neuron: IzhikevichParams) -> Bundle:
        code = PopulationCode(float(rng[0]), float(rng[1]), neurons_per_bundle, width_steps)
        return Bundle(name, role, (code,), neuron)  # type: ignore[arg-type]

    return (
        tuple(make(theta_name(k), "input", r, input_neuron) for k, r in enumerate(theta_ranges))
        + tuple(make(xdot_name(k), "input", r, input_neuron) for k, r in enumerate(xdot_ranges))
        + tuple(make(thetadot_name(k), "output", r, output_neuron) for k, r in enumerate(thetadot_ranges))
    )


def data_ranges(values: np.ndarray, margin: float = 0.0) -> list[tuple[float, float]]:
    """Per-column [min, max] of training data (the paper's choice), widened by ``margin`` of the span.

    A column with a single value gets the unit range centred on it (a code needs lo < hi).
    """
    lo, hi = values.min(axis=0), values.max(axis=0)
    flat = ~(hi > lo)
    lo, hi = np.where(flat, lo - 0.5, lo), np.where(flat, hi + 0.5, hi)
    span = hi - lo
    return [(float(a - margin * s), float(b + margin * s)) for a, b, s in zip(lo, hi, span)]
