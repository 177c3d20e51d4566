"""The Izhikevich neuron's loops for the Numba kernels: dv/dt = 0.04 v^2 + 5 v + 140 - u + I, du/dt = a (b v - u)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ....model.neurons import SPIKE_THRESHOLD_MV, IzhikevichParams
from .base import NumbaNeuron

PEAK = SPIKE_THRESHOLD_MV  # the threshold is fixed: a compile-time constant keeps the v loop fast


class Izhikevich(IntEnum):
    """The kernels' tag of an Izhikevich population (:class:`~.base.NumbaNeuron`)."""

    TAG = 0


def numbers(neuron: IzhikevichParams) -> tuple[float, float, float, float]:
    """(a, b, c, d): the v loop reads none, the u loop a and b; c is v after a spike, d the jump of u."""
    return neuron.a, neuron.b, neuron.c, neuron.d


def v_substep(
    tag: IntEnum,
    v: np.ndarray,
    u: np.ndarray,
    cur: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    peak: np.ndarray,
    h: float,
    n: int,
) -> None:
    """One Euler sub-step of v (mV) below the fixed threshold (NeMo's scheme)."""
    for i in range(n):
        vi = v[i]
        nv = vi + h * ((0.04 * vi + 5.0) * vi + 140.0 - u[i] + cur[i])
        v[i] = nv if vi < PEAK else vi


def u_step(tag: IntEnum, u: np.ndarray, v: np.ndarray, p0: np.ndarray, p1: np.ndarray, dt: float, n: int) -> None:
    """One Euler step of the recovery variable u with the new v (``p0``: a, ``p1``: b)."""
    for i in range(n):
        u[i] += dt * p0[i] * (p1[i] * v[i] - u[i])


NEURON = NumbaNeuron(IzhikevichParams, Izhikevich.TAG, numbers, v_substep, u_step)
