"""Tuning toolkit: single-neuron phase-plane analysis and simulated rheobase (paper §II-F).

See :mod:`dmsnn.tuning.analysis` (pure functions) and :mod:`dmsnn.tuning.plots` (figures).
"""

from .analysis import (
    Equilibrium,
    classify,
    describe,
    equilibria,
    fi_curve,
    firing_rate,
    four_pre_response,
    hopf_current,
    linearization,
    min_weight_to_fire,
    phase_trajectory,
    rheobase,
    simulate_neuron,
    u_nullcline,
    v_nullcline,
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
