"""Algorithm 1 of the paper (§II-F) and what it stands on: the single neuron's phase plane and simulated rheobase,
the rules for C_E and S, and ``dmsnn tune``.

See :mod:`dmsnn.tuning.phase_plane` (closed form), :mod:`dmsnn.tuning.responses` (simulated on the engine),
:mod:`dmsnn.tuning.rules` (C_E and S), :mod:`dmsnn.tuning.algorithm1` (the search: it trains and servoes),
:mod:`dmsnn.tuning.run` (``dmsnn tune``: the search, its figures and report) and :mod:`dmsnn.tuning.plots` (figures).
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
