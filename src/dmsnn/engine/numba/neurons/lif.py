"""The leaky integrate-and-fire neuron's loops for the Numba kernels: dv/dt = (v_rest - v) / tau_m + I, v held while
u (the refractory time left, ms) is positive."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ....model.neurons import LifParams
from .base import NumbaNeuron


class Lif(IntEnum):
    """The kernels' tag of a LIF population (:class:`~.base.NumbaNeuron`)."""

    TAG = 0


def numbers(neuron: LifParams) -> tuple[float, float, float, float]:
    """(tau_m, v_rest, v_reset, t_ref): the v loop reads tau_m and v_rest; a spike sets v to v_reset and adds
    t_ref to u."""
    return neuron.tau_m, neuron.v_rest, neuron.v_reset, neuron.t_ref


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
    """One Euler sub-step of v (mV) of the neurons below threshold and not refractory (``p0``: tau_m, ``p1``:
    v_rest)."""
    for i in range(n):
        vi = v[i]
        nv = vi + h * ((p1[i] - vi) / p0[i] + cur[i])
        v[i] = nv if vi < peak[i] and u[i] <= 0.0 else vi


def u_step(tag: IntEnum, u: np.ndarray, v: np.ndarray, p0: np.ndarray, p1: np.ndarray, dt: float, n: int) -> None:
    """The refractory time left falls by dt (ms), not below 0."""
    for i in range(n):
        w = u[i] - dt
        u[i] = w * (1.0 if w > 0.0 else 0.0)


NEURON = NumbaNeuron(LifParams, Lif.TAG, numbers, v_substep, u_step)
