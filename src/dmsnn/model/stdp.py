"""STDP learning windows: the paper's symmetric rule (paper eq. 15) and antisymmetric rule (eq. 14)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..params import choice, layout_param, number, param

RuleKind = Literal["symmetric", "antisymmetric"]
DecaySign = Literal["negative", "printed"]
Pairing = Literal["nearest", "all"]
STDP_AMPLITUDE = number(0.0, 100.0)
TIME_CONSTANT = number(0.0, 1000.0, lo_open=True)


@dataclass(frozen=True)
class StdpRule:
    """A spike-timing window Delta w(Delta t), Delta t = t_post - t_pre in ms.

    symmetric:      S (1 - (Dt/tau1)^2) exp(-|Dt|/tau2)   (potentiation for |Dt| < tau1)
    antisymmetric:  -S_a exp(Dt/tau_a) for Dt <= 0, S_b exp(-Dt/tau_b) for Dt > 0

    The paper prints the symmetric decay as exp(+|Dt|/tau2), which grows with |Dt|:
    within the 30 ms window the depression lobe then outweighs potentiation and drives
    every weight to C_I. ``decay_sign="negative"`` (default) uses exp(-|Dt|/tau2); the
    printed form stays selectable as ``decay_sign="printed"``. The printed
    antisymmetric depression term exp(-Dt/tau_a) for Dt <= 0 likewise grows with |Dt|;
    we use the decaying exp(Dt/tau_a) = exp(-|Dt|/tau_a).

    ``pairing`` chooses which spike pairs inside ``window_ms`` count: ``"nearest"``
    (NeMo-style: for each post spike, the nearest pre spike among those whose Dt falls
    in the potentiating part of the window and the nearest among those in the
    depressing part) or ``"all"`` (every pair).
    """

    kind: RuleKind = param("symmetric", choice("symmetric", "antisymmetric"), "", "learning window", paper=True)
    s: float = layout_param(
        0.005, STDP_AMPLITUDE, "", "symmetric amplitude S (the paper's 0.05 saturates with 1 ms pulses)"
    )
    tau1_ms: float = param(20.0, TIME_CONSTANT, "ms", "symmetric: potentiation for |dt| < tau1", paper=True)
    tau2_ms: float = param(18.0, TIME_CONSTANT, "ms", "symmetric: decay of the window", paper=True)
    s_a: float = param(0.005, number(0.0, 100.0), "", "antisymmetric depression amplitude S_a")
    s_b: float = param(0.005, number(0.0, 100.0), "", "antisymmetric potentiation amplitude S_b")
    tau_a_ms: float = param(20.0, TIME_CONSTANT, "ms", "antisymmetric depression time constant")
    tau_b_ms: float = param(20.0, TIME_CONSTANT, "ms", "antisymmetric potentiation time constant")
    window_ms: float = param(30.0, TIME_CONSTANT, "ms", "spike pairs with |dt| above this do not count", paper=True)
    decay_sign: DecaySign = param(
        "negative", choice("negative", "printed"), "", 'symmetric decay exp(-|dt|/tau2); "printed": exp(+|dt|/tau2)'
    )
    pairing: Pairing = param("nearest", choice("nearest", "all"), "", "which spike pairs count (NeMo: nearest)")

    def __call__(self, dt_ms: float | np.ndarray) -> np.ndarray:
        """Weight change for spike-time differences ``dt_ms`` (0 outside the window)."""
        dt = np.asarray(dt_ms, dtype=float)
        if self.kind == "symmetric":
            sign = -1.0 if self.decay_sign == "negative" else 1.0
            dw = self.s * (1.0 - (dt / self.tau1_ms) ** 2) * np.exp(sign * np.abs(dt) / self.tau2_ms)
        else:
            dw = np.where(
                dt <= 0,
                -self.s_a * np.exp(-np.abs(dt) / self.tau_a_ms),
                self.s_b * np.exp(-dt / self.tau_b_ms),
            )
        return np.where(np.abs(dt) <= self.window_ms, dw, 0.0)

    def table(self, dt_step_ms: float) -> np.ndarray:
        """Window sampled at multiples of the time step: entry k is Dt = (k - K) * step, |Dt| <= window."""
        half = int(np.floor(self.window_ms / dt_step_ms + 1e-9))
        return self(np.arange(-half, half + 1) * dt_step_ms)
