"""Algorithm 1's two computed quantities made explicit: C_E from I*, and S for a given Itr*.

C_E (excitatory bound). At the end of training the synapses from an output neuron's
preferred inputs sit near C_E. With the engine's one-step current pulses, k inputs firing
at r_k spikes/ms inject on average C_E * sum(r_k) into the output neuron. C_E is chosen
so that this drive, on top of the control-time bias, brings the output neuron to the
current that gives it the target firing rate:

    C_E = (I_target - bias * I*_out) / (rho * R),

where R (spikes/ms) is the input spike rate the population code produces (sum over input
bundles of the f–I rate of every neuron at its Gaussian current, averaged over encoded
values), I_target the current at which the output neuron fires at ``target_rate_hz``
(from its simulated f–I curve), and rho the fraction of the co-active synapses that
reach C_E (a stated assumption, default 0.5: only neighbours close to the right output
value are potentiated to the bound). The default target, 15 Hz, gives an active output
neuron one to two spikes per 100 ms readout window; for the paper's 2-DOF network the rule
then gives C_E ≈ 5 against the paper's 4.

S (learning rate). Measure g, the potentiation per iteration and per unit S of the most
often co-active pairs (the ``quantile`` of pairs), by a probe run whose S is so small that
the weights stay near zero (the outputs are then teacher-driven, as early in training).
S is then set so that these pairs would reach C_E after ``fill`` * Itr* iterations:

    S = C_E / (fill * Itr* * g).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..model import NetworkSpec
from ..model.network import floored
from ..model.neurons import NeuronModel
from ..training.trainer import learn
from .responses import fi_curve


def input_spike_rate(
    spec: NetworkSpec, n_positions: int = 9, values: Mapping[str, np.ndarray] | None = None, n_samples: int = 100
) -> float:
    """R: mean total spikes per ms of all input neurons. A 1-D bundle's (the paper's layout) over ``n_positions``
    values across its range; a product-code bundle's (the conjunctive layout's, whose joint posture and direction
    space has no one range to sweep) over the first ``n_samples`` of the training ``values`` given for it, from its
    currents as the engine gets them (floored)."""
    total = 0.0
    for b in spec.inputs:
        peak = spec.drive.input_current * b.neuron.bifurcation_current
        if len(b.codes) == 1:
            code = b.codes[0]
            currents = peak * code.encode(np.linspace(code.lo, code.hi, n_positions))  # (positions, size)
        elif values is not None and b.name in values:
            act = b.encode_batch(np.asarray(values[b.name])[:n_samples])  # (samples, size)
            currents = floored(peak * act, act, spec.drive.input_floor)
        else:
            raise ValueError(f"input bundle {b.name} is a product code: its rate needs the training values")
        on = currents > 0  # most of a product code is off at any one value: only the others are simulated
        rates_hz = np.zeros(currents.shape)
        rates_hz[on] = fi_curve(b.neuron, currents[on])
        if not on.all():
            rates_hz[~on] = fi_curve(b.neuron, [0.0])[0]
        total += rates_hz.sum(axis=1).mean() / 1000.0
    return float(total)


def current_for_rate(params: NeuronModel, rate_hz: float, i_max: float | None = None, n: int = 400) -> float:
    """Smallest constant current at which the neuron fires at least ``rate_hz`` (from its simulated f–I curve)."""
    i_star = params.bifurcation_current
    currents = np.linspace(0.0, i_max if i_max is not None else 10 * max(i_star, 1.0), n)
    rates = fi_curve(params, currents)
    above = np.nonzero(rates >= rate_hz)[0]
    if above.size == 0:
        raise ValueError(f"the neuron does not reach {rate_hz} Hz below I = {currents[-1]:.1f}")
    return float(currents[above[0]])


def excitatory_bound(
    spec: NetworkSpec, target_rate_hz: float = 15.0, rho: float = 0.5, values: Mapping[str, np.ndarray] | None = None
) -> dict[str, float]:
    """C_E from the rule above, with the quantities it is made of (``values``: the training values, which a
    product-code input layer's rate is averaged over: :func:`input_spike_rate`)."""
    out = spec.outputs[0].neuron
    r = input_spike_rate(spec, values=values)
    i_target = current_for_rate(out, target_rate_hz)
    bias = spec.drive.output_bias * out.bifurcation_current
    c_e = (i_target - bias) / (rho * r)
    return {
        "c_e": float(c_e),
        "input_rate_per_ms": r,
        "i_target": i_target,
        "bias": bias,
        "I_star_out": out.bifurcation_current,
    }


@dataclass(frozen=True)
class LearningRate:
    s: float
    g_per_iteration: float
    probe_iterations: int


def learning_rate(
    spec: NetworkSpec,
    values: dict[str, np.ndarray],
    itr_star: int,
    c_e: float,
    fill: float = 1.0,
    quantile: float = 0.99,
    probe_iterations: int = 300,
    probe_s: float = 1e-6,
) -> LearningRate:
    """S for a given Itr* (rule above), measured on the first ``probe_iterations`` training samples."""
    probe = replace(spec, stdp=replace(spec.stdp, s=probe_s, s_a=probe_s, s_b=probe_s))
    head = {k: v[:probe_iterations] for k, v in values.items()}
    res = learn(probe, head, [len(next(iter(head.values())))])
    gain = res.sim.weights.exc / (probe_s * probe_iterations)
    positive = gain[gain > 0]
    if positive.size == 0:
        raise ValueError("the probe run potentiated no synapse: inputs and teacher never fire together")
    g = float(np.quantile(positive, quantile))
    return LearningRate(s=c_e / (fill * itr_star * g), g_per_iteration=g, probe_iterations=probe_iterations)


def rule_summary(spec: NetworkSpec, values: dict[str, np.ndarray], itr_star: int, **kw: Any) -> dict[str, float]:
    """C_E and S for this network and data, as the tuning rules compute them."""
    ce = excitatory_bound(spec, values=values)
    lr = learning_rate(spec, values, itr_star, ce["c_e"], **kw)
    return {**ce, "s": lr.s, "g_per_iteration": lr.g_per_iteration}


__all__ = ["LearningRate", "current_for_rate", "excitatory_bound", "input_spike_rate", "learning_rate", "rule_summary"]
