"""Izhikevich neuron parameters and their closed-form bifurcation current (paper §II-C, §II-F)."""

from __future__ import annotations

from dataclasses import dataclass

SPIKE_THRESHOLD_MV = 30.0
"""Membrane potential (mV) at which a spike is emitted and the state reset (paper eq. 11)."""


@dataclass(frozen=True)
class IzhikevichParams:
    """Parameters of dv/dt = 0.04 v^2 + 5 v + 140 - u + I, du/dt = a (b v - u).

    ``a`` (1/ms) is the recovery rate, ``b`` the sensitivity of ``u`` to ``v``,
    ``c`` (mV) the reset potential and ``d`` (mV/ms) the after-spike jump of ``u``.
    """

    a: float
    b: float
    c: float
    d: float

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
