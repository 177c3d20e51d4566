"""The Izhikevich neuron (paper §II-C), the paper's model: parameters, closed-form I* and rest (paper §II-F)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .base import NeuronModel, Parameter

SPIKE_THRESHOLD_MV = 30.0
"""Membrane potential (mV) at which a spike is emitted and the state reset (paper eq. 11)."""


@dataclass(frozen=True)
class IzhikevichParams(NeuronModel):
    """Parameters of dv/dt = 0.04 v^2 + 5 v + 140 - u + I, du/dt = a (b v - u).

    ``a`` (1/ms) is the recovery rate, ``b`` the sensitivity of ``u`` to ``v``,
    ``c`` (mV) the reset potential and ``d`` (mV/ms) the after-spike jump of ``u``.
    """

    a: float
    b: float
    c: float
    d: float

    model: ClassVar[str] = "izhikevich"
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("a", "1/ms", 0.0, 1.0, "recovery rate", lo_open=True),
        Parameter("b", "1", -1.0, 1.0, "sensitivity of u to v"),
        Parameter("c", "mV", -100.0, 0.0, "reset potential"),
        Parameter("d", "mV/ms", -50.0, 50.0, "after-spike jump of u"),
    )
    u_meaning: ClassVar[str] = "recovery variable (mV/ms)"
    # v advances while it is below threshold (NeMo's scheme); the product by int(...) keeps the IEEE result
    brian2_substep: ClassVar[str] = """k1 = 0.04 * v
k2 = k1 + 5.0
k3 = k2 * v
k4 = k3 + 140.0
k5 = k4 - u
k6 = k5 + cur
k7 = h * k6
k8 = v + k7
v = k8 * int(v < v_peak) + v * int(v >= v_peak)
"""
    brian2_u_step: ClassVar[str] = """m1 = b * v
m2 = m1 - u
m3 = dt_step * a
m4 = m3 * m2
u = u + m4
"""
    brian2_reset: ClassVar[str] = "v = c\nu = u + d"

    @property
    def bifurcation_current(self) -> float:
        """I* (pA-like model units): the constant input at which the nullclines touch.

        Setting u = b v in f(v, u) = 0 gives 0.04 v^2 + (5 - b) v + 140 + I = 0, which
        has a double root when I* = (5 - b)^2 / 0.16 - 140 (paper §II-F). Valid as the
        spiking onset where the saddle-node bifurcation comes first; see
        :mod:`dmsnn.tuning` for the cases where a Hopf bifurcation precedes it.
        """
        return (5.0 - self.b) ** 2 / 0.16 - 140.0

    @property
    def resting_state(self) -> tuple[float, float]:
        """(v, u) of the stable equilibrium at I = 0, or (c, b c) when there is none."""
        disc = (5.0 - self.b) ** 2 - 4 * 0.04 * 140.0
        if disc < 0:
            return self.c, self.b * self.c
        v = (-(5.0 - self.b) - disc**0.5) / (2 * 0.04)
        return v, self.b * v

    @property
    def spike_threshold(self) -> float:
        return SPIKE_THRESHOLD_MV

    def kernel_params(self) -> tuple[float, float, float, float]:
        return self.a, self.b, self.c, self.d
