"""A tiny network shared by the engine tests and the peers' (``from networks import tiny_spec``): the paper's two
neuron types and one 1-joint differential map of 8-neuron bundles, small enough for any simulator."""

from __future__ import annotations

from dmsnn.model import IzhikevichParams, NetworkSpec
from dmsnn.model.layouts import SeparateLayout, Task

FAST = IzhikevichParams(0.1, 0.2, -65.0, 2.0)  # sensory (input) neuron
OUT = IzhikevichParams(0.02, 0.15, -55.0, 6.0)  # motor (output) neuron
N_PER = 8  # neurons per bundle


def tiny_spec(**kw) -> NetworkSpec:
    """theta1, xdot1 -> thetadot1 on fixed ranges; ``kw`` go to NetworkSpec (synapses, STDP, inhibition)."""
    ranges = {"theta1": (0.0, 1.0), "xdot1": (-1.0, 1.0), "thetadot1": (-2.0, 2.0)}
    layout = SeparateLayout(Task.differential_map(1, 1), N_PER, 1.5, neurons_per_bundle=N_PER, width_steps=1.5)
    bundles = layout.bundles(ranges, FAST, OUT)
    return NetworkSpec(bundles, **kw)
