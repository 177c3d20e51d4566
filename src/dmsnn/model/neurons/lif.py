"""A current-based leaky integrate-and-fire neuron, the model neuromorphic chips (Loihi, SpiNNaker) run.

dv/dt = (v_rest - v) / tau_m + I, with I in mV/ms as in the Izhikevich model (the current divided by the
membrane capacitance), so that a synaptic pulse of weight w for one step raises v by about w dt, as it does
there, and the weight bounds carry over. At v >= v_th the neuron spikes, v is set to v_reset and held there
for t_ref ms. The second state variable ``u`` is
the refractory time left (ms): the reset adds t_ref to it, each step takes dt off (not below 0), and v is not
integrated while it is positive. Synaptic input arrives as the engine's one-step current pulses, as for the
Izhikevich neuron, so the network is the same and only the neuron differs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .base import NeuronModel, Parameter


@dataclass(frozen=True)
class LifParams(NeuronModel):
    """Parameters of a leaky integrate-and-fire neuron: membrane time constant ``tau_m`` (ms), resting, reset and
    threshold potentials ``v_rest``, ``v_reset``, ``v_th`` (mV) and refractory period ``t_ref`` (ms)."""

    tau_m: float
    v_rest: float
    v_reset: float
    v_th: float
    t_ref: float

    model: ClassVar[str] = "lif"
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("tau_m", "ms", 1.0, 1000.0, "membrane time constant"),
        Parameter("v_rest", "mV", -100.0, 0.0, "resting potential"),
        Parameter("v_reset", "mV", -100.0, 0.0, "potential after a spike (below v_th)"),
        Parameter("v_th", "mV", -100.0, 30.0, "threshold (above v_rest and v_reset)"),
        Parameter("t_ref", "ms", 0.0, 100.0, "refractory period: v held at v_reset"),
    )
    u_meaning: ClassVar[str] = "refractory time left (ms)"
    brian2_substep: ClassVar[str] = """k1 = v_rest - v
k2 = k1 / tau_m
k3 = k2 + cur
k4 = h * k3
k5 = v + k4
g1 = int(v < v_peak) * int(u <= 0)
v = k5 * g1 + v * (1 - g1)
"""
    brian2_u_step: ClassVar[str] = """m1 = u - dt_step
u = m1 * int(m1 > 0)
"""
    brian2_reset: ClassVar[str] = "v = v_reset\nu = u + t_ref"

    def __post_init__(self) -> None:
        if not (self.v_th > self.v_rest and self.v_th > self.v_reset):
            raise ValueError(
                f"v_th ({self.v_th} mV) must be above v_rest ({self.v_rest} mV) and v_reset ({self.v_reset} mV)"
            )

    @property
    def bifurcation_current(self) -> float:
        """The rheobase, (v_th - v_rest) / tau_m (mV/ms): the steady state v_rest + tau_m I reaches threshold only
        above it."""
        return (self.v_th - self.v_rest) / self.tau_m

    @property
    def resting_state(self) -> tuple[float, float]:
        return self.v_rest, 0.0

    @property
    def spike_threshold(self) -> float:
        return self.v_th

    def kernel_params(self) -> tuple[float, float, float, float]:
        return self.tau_m, self.v_rest, self.v_reset, self.t_ref

    def firing_rate_hz(self, current: float) -> float:
        """The continuous-time rate under a constant current: 1 / (t_ref + tau_m ln((v_inf - v_reset) / (v_inf -
        v_th))), v_inf = v_rest + tau_m I; 0 at or below the rheobase. The engine's rate differs by its Euler sub-steps
        and by spikes falling on whole steps of dt."""
        v_inf = self.v_rest + self.tau_m * current
        if current <= self.bifurcation_current:
            return 0.0
        period_ms = self.t_ref + self.tau_m * math.log((v_inf - self.v_reset) / (v_inf - self.v_th))
        return 1000.0 / period_ms
