"""The Brian2 backend's neuron models: a registry from a model class to its update as Brian2 statements.

Each update is written one binary operation per statement, so that Brian2's code generation, which passes
expressions through SymPy and reorders sums and products, keeps the IEEE order of the Numba kernels' loops
(:mod:`dmsnn.engine.numba.neurons`): the two backends give the same bits. The statements read the state ``v``,
``u``, the step's current ``cur``, the sub-step ``h`` and the step ``dt_step`` (ms), the threshold ``v_peak`` and
the model's parameters by their config names (:attr:`~dmsnn.model.neurons.NeuronModel.parameters`). A new model
is one entry in :data:`BRIAN2_NEURONS`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...model.neurons import IzhikevichParams, LifParams, NeuronModel


@dataclass(frozen=True)
class Brian2Neuron:
    """One neuron model's update: ``substep`` (one sub-step of v, ending with ``v = ...``), ``u_step`` (one step of
    u with the new v, ending with ``u = ...``) and ``reset`` (after a spike)."""

    substep: str
    u_step: str
    reset: str


BRIAN2_NEURONS: dict[type[NeuronModel], Brian2Neuron] = {
    # v advances while it is below threshold (NeMo's scheme); the product by int(...) keeps the IEEE result
    IzhikevichParams: Brian2Neuron(
        substep="""k1 = 0.04 * v
k2 = k1 + 5.0
k3 = k2 * v
k4 = k3 + 140.0
k5 = k4 - u
k6 = k5 + cur
k7 = h * k6
k8 = v + k7
v = k8 * int(v < v_peak) + v * int(v >= v_peak)
""",
        u_step="""m1 = b * v
m2 = m1 - u
m3 = dt_step * a
m4 = m3 * m2
u = u + m4
""",
        reset="v = c\nu = u + d",
    ),
    LifParams: Brian2Neuron(
        substep="""k1 = v_rest - v
k2 = k1 / tau_m
k3 = k2 + cur
k4 = h * k3
k5 = v + k4
g1 = int(v < v_peak) * int(u <= 0)
v = k5 * g1 + v * (1 - g1)
""",
        u_step="""m1 = u - dt_step
u = m1 * int(m1 > 0)
""",
        reset="v = v_reset\nu = u + t_ref",
    ),
}


def brian2_neuron(model: type[NeuronModel]) -> Brian2Neuron:
    """The Brian2 backend's statements for neuron model ``model`` (ValueError naming it if there are none)."""
    if model not in BRIAN2_NEURONS:
        have = ", ".join(m.model for m in BRIAN2_NEURONS)
        raise ValueError(f"the brian2 backend has no statements for neuron model {model.model!r} (it has {have})")
    return BRIAN2_NEURONS[model]
