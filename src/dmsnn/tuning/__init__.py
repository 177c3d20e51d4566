"""Tuning toolkit: single-neuron phase-plane analysis and simulated rheobase (paper §II-F).

See :mod:`dmsnn.tuning.phase_plane` (closed form), :mod:`dmsnn.tuning.responses` (simulated on the engine) and
:mod:`dmsnn.tuning.plots` (figures).
"""

from .phase_plane import Equilibrium, classify, equilibria, hopf_current, linearization, u_nullcline, v_nullcline
from .responses import (
    describe,
    fi_curve,
    firing_rate,
    four_pre_response,
    min_weight_to_fire,
    phase_trajectory,
    rheobase,
    simulate_neuron,
)

__all__ = [
    "Equilibrium",
    "classify",
    "describe",
    "equilibria",
    "fi_curve",
    "firing_rate",
    "four_pre_response",
    "hopf_current",
    "linearization",
    "min_weight_to_fire",
    "phase_trajectory",
    "rheobase",
    "simulate_neuron",
    "u_nullcline",
    "v_nullcline",
]
