"""The closed-form phase plane of the Izhikevich neuron (paper §II-C, §II-F, Algorithm 1 lines 3-5): nullclines,
equilibria, their linearisation and type, and the Andronov-Hopf current. Pure functions of the parameters, no
engine; the simulated responses are :mod:`dmsnn.tuning.responses`.

Model (eqs. update_v, update_u, reset), v in mV, u in the same units as dv/dt times ms
("mV"), I in model current units, time in ms::

    dv/dt = f(v, u) = 0.04 v^2 + 5 v + 140 - u + I
    du/dt = g(v, u) = a (b v - u)
    if v >= 30 mV:  v <- c,  u <- u + d

Phase-plane facts used here:

* v-nullcline: u = 0.04 v^2 + 5 v + 140 + I; u-nullcline: u = b v.
* Equilibria: 0.04 v^2 + (5 - b) v + 140 + I = 0 -- two roots below, one double root at
  and none above I* = (5 - b)^2 / 0.16 - 140 (:attr:`IzhikevichParams.bifurcation_current`),
  where the stable equilibrium and the saddle merge at v_sn = -(5 - b) / 0.08.
* Linearisation (paper eq. 16): L = [[0.08 v + 5, -1], [a b, -a]], with
  trace = 0.08 v + 5 - a and det = a (b - 0.08 v - 5).
* trace = 0 at v_H = (a - 5) / 0.08 where det = a (b - a): an Andronov-Hopf point of the
  rest branch only when b > a (then v_H < v_sn, on the lower branch, at I_H < I*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dmsnn.errors import ConfigError
from dmsnn.model.neurons import IzhikevichParams, neuron_from_table

__all__ = [
    "Equilibrium",
    "izhikevich_neuron",
    "v_nullcline",
    "u_nullcline",
    "equilibria",
    "linearization",
    "classify",
    "hopf_current",
]

DOUBLE_ROOT_RTOL = 1e-9
"""Relative tolerance (on the discriminant, relative to (5 - b)^2) for a double equilibrium."""

CLASSIFY_TOL = 1e-9
"""Relative tolerance of :func:`classify` for det == 0 and trace == 0."""


def izhikevich_neuron(table: Any, field: str) -> IzhikevichParams:
    """The Izhikevich neuron of a validated config table (``field`` names it in the error): the nullcline analysis
    and Algorithm 1, which steps its ``b``, are the paper's, written for this model."""
    neuron = neuron_from_table(table)
    if not isinstance(neuron, IzhikevichParams):
        raise ConfigError(
            f"{field}.model is {neuron.model!r}: the nullcline analysis and Algorithm 1 (dmsnn tune) are written "
            "for the izhikevich neuron; the simulated f-I curve and rheobase take any model"
        )
    return neuron


def v_nullcline(v: np.ndarray | float, current: float) -> np.ndarray | float:
    """u (mV) on the v-nullcline dv/dt = 0: ``0.04 v^2 + 5 v + 140 + I``.

    Parameters
    ----------
    v : membrane potential(s), mV.
    current : constant input I, model current units.
    """
    v = np.asarray(v, dtype=float) if not np.isscalar(v) else float(v)
    return 0.04 * v * v + 5.0 * v + 140.0 + current


def u_nullcline(params: IzhikevichParams, v: np.ndarray | float) -> np.ndarray | float:
    """u (mV) on the u-nullcline du/dt = 0: ``b v`` (v in mV)."""
    v = np.asarray(v, dtype=float) if not np.isscalar(v) else float(v)
    return params.b * v


@dataclass(frozen=True)
class Equilibrium:
    """One equilibrium (v*, u*) and its linear stability.

    Attributes
    ----------
    v, u : equilibrium state, mV.
    eigenvalues : complex ndarray (2,), 1/ms, eigenvalues of :func:`linearization`, sorted by
        real part then imaginary part.
    trace, det : trace (1/ms) and determinant (1/ms^2) of the linearisation.
    kind : :func:`classify` result ("saddle", "stable node", ..., "saddle-node").
    """

    v: float
    u: float
    eigenvalues: np.ndarray = field(compare=False)
    trace: float
    det: float
    kind: str

    @property
    def stable(self) -> bool:
        """True for stable nodes and foci (both eigenvalues with negative real part)."""
        return self.kind.startswith("stable")


def linearization(params: IzhikevichParams, v: float) -> np.ndarray:
    """Jacobian L of (f, g) at membrane potential ``v`` (mV) (paper eq. 16).

    ``L = [[0.08 v + 5, -1], [a b, -a]]`` (1/ms); it does not depend on u or I.
    """
    return np.array([[0.08 * v + 5.0, -1.0], [params.a * params.b, -params.a]], dtype=float)


def classify(L: np.ndarray, tol: float = CLASSIFY_TOL) -> str:
    """Type of a planar equilibrium from its 2x2 linearisation ``L``.

    Returns one of "saddle" (det < 0), "saddle-node" (det == 0 within ``tol`` relative to
    max(1, max|L_ij|)^2), "center" (trace == 0 within ``tol`` relative to max(1, max|L_ij|),
    det > 0), "stable node" / "unstable node" (real eigenvalues, trace^2 >= 4 det),
    "stable focus" / "unstable focus" (complex eigenvalues) by the sign of the trace.
    """
    L = np.asarray(L, dtype=float)
    if L.shape != (2, 2):
        raise ValueError(f"L must be 2x2, got shape {L.shape}")
    scale = max(1.0, float(np.max(np.abs(L))))
    tr = float(L[0, 0] + L[1, 1])
    det = float(L[0, 0] * L[1, 1] - L[0, 1] * L[1, 0])
    if abs(det) <= tol * scale * scale:
        return "saddle-node"
    if det < 0:
        return "saddle"
    if abs(tr) <= tol * scale:
        return "center"
    stability = "stable" if tr < 0 else "unstable"
    shape = "node" if tr * tr - 4.0 * det >= 0 else "focus"
    return f"{stability} {shape}"


def _equilibrium(params: IzhikevichParams, v: float, kind: str | None = None) -> Equilibrium:
    L = linearization(params, v)
    ev = np.linalg.eigvals(L).astype(complex)
    ev = ev[np.lexsort((ev.imag, ev.real))]
    tr = float(np.trace(L))
    det = float(np.linalg.det(L)) if kind is None else 0.0
    return Equilibrium(float(v), float(params.b * v), ev, tr, det, kind or classify(L))


def equilibria(params: IzhikevichParams, current: float) -> list[Equilibrium]:
    """Equilibria of the model under constant input ``current``, ordered by increasing v.

    Solves 0.04 v^2 + (5 - b) v + 140 + I = 0 on the u-nullcline u = b v: two equilibria for
    I < I* (the lower one the rest state, the upper one a saddle), one double root
    ("saddle-node", det = 0) when I equals I* within a relative tolerance of
    :data:`DOUBLE_ROOT_RTOL` on the discriminant, and none for I > I* (tonic spiking).
    """
    p = 5.0 - params.b
    disc = p * p - 0.16 * (140.0 + current)
    if abs(disc) <= DOUBLE_ROOT_RTOL * p * p:
        return [_equilibrium(params, -p / 0.08, kind="saddle-node")]
    if disc < 0:
        return []
    sq = math.sqrt(disc)
    # numerically stable quadratic roots (avoid cancellation in -p + sq)
    q = -0.5 * (p + math.copysign(sq, p))
    roots = sorted({q / 0.04, (140.0 + current) / q} if q != 0 else {0.0})
    return [_equilibrium(params, v) for v in roots]


def hopf_current(params: IzhikevichParams) -> float | None:
    """Current I_H of the Andronov-Hopf bifurcation of the rest state, or None.

    The trace of the linearisation vanishes at v_H = (a - 5) / 0.08, where det = a (b - a).
    That is a Hopf point (eigenvalues ±i sqrt(det)) only if det > 0, i.e. b > a; then
    v_H < v_sn = -(5 - b) / 0.08 lies on the lower (rest) branch, reached at

        I_H = -(0.04 v_H^2 + (5 - b) v_H + 140)  <  I*.

    So for b > a the rest state already loses stability at I_H, before the saddle-node
    I* where it disappears: the paper's I* is then only an upper bound of the rheobase
    (the Hopf is typically subcritical, so a spiking cycle may even coexist slightly below
    I_H). For b <= a (e.g. the integrator a = 0.02, b = -0.1) the trace-zero point is a
    neutral saddle on the upper branch, there is no Hopf point, and spiking starts at the
    saddle-node I*: returns None.
    """
    if not params.b > params.a:
        return None
    v_h = (params.a - 5.0) / 0.08
    return float(-(0.04 * v_h * v_h + (5.0 - params.b) * v_h + 140.0))
