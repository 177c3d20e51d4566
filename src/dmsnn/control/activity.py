"""Activity as a cost: the spikes and synaptic events of a spiking controller, per control period and per reach.

Neuromorphic chips spend energy per spike and per synaptic event (a spike delivered to one synapse), so these counts
are the figure their energy is reported from (docs/export.md). A synaptic event here is a spike reaching a synapse of
nonzero weight: an input spike reaches each output through its excitatory and its inhibitory synapse where that
weight is not 0, an output spike the other neurons of its bundle through the lateral kernel where it is not 0. The
fan-out is taken from the weights a controller starts with (an adapting controller's weights change as it learns;
its count keeps the starting fan-out).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..engine import Raster


def synaptic_fanout(exc: np.ndarray, inh: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """Synapses of nonzero weight each neuron's spike reaches, inputs first then outputs, shape (n_neurons,).

    ``exc``, ``inh``: (n_inputs, n_outputs) input→output weights; ``lateral``: (n_outputs, n_outputs), row k the
    weights of output k onto the others."""
    inputs = np.count_nonzero(exc, axis=1) + np.count_nonzero(inh, axis=1)
    return np.concatenate([inputs, np.count_nonzero(lateral, axis=1)]).astype(np.int64)


@dataclass
class Activity:
    """Counts of one reach (a servo trial): the control periods commanded and, over them and the warm-up before the
    first, the spikes of the input and output layers and the synaptic events they caused."""

    n_inputs: int
    fanout: np.ndarray = field(repr=False)  # synapses each neuron reaches (:func:`synaptic_fanout`)
    dt_ms: float  # the simulation step
    periods: int = 0
    steps: int = 0  # simulation steps (dt each), the warm-up included
    warmup_steps: int = 0
    input_spikes: int = 0
    output_spikes: int = 0
    synaptic_events: int = 0

    def add(self, raster: Raster, n_steps: int, warmup: bool = False) -> None:
        """Count the spikes of one run of ``n_steps`` steps (a control period, or part of the warm-up)."""
        neurons = raster.neurons
        n_in = int(np.count_nonzero(neurons < self.n_inputs))
        self.input_spikes += n_in
        self.output_spikes += len(neurons) - n_in
        self.synaptic_events += int(self.fanout[neurons].sum())
        self.steps += int(n_steps)
        if warmup:
            self.warmup_steps += int(n_steps)
        else:
            self.periods += 1

    def clear(self) -> None:
        """Start a new reach."""
        self.periods = self.steps = self.warmup_steps = 0
        self.input_spikes = self.output_spikes = self.synaptic_events = 0

    def snapshot(self) -> Activity:
        """A copy of the counts so far (what a trial keeps)."""
        return Activity(
            self.n_inputs, self.fanout, self.dt_ms, self.periods, self.steps, self.warmup_steps,
            self.input_spikes, self.output_spikes, self.synaptic_events,
        )  # fmt: skip

    @property
    def spikes(self) -> int:
        return self.input_spikes + self.output_spikes


def activity_summary(reaches: list[Activity]) -> dict[str, Any]:
    """Per control period and per reach (mean over ``reaches``): input, output and all spikes, synaptic events;
    per period means the totals of the reaches over their commanded periods (the warm-up's share included, as it is
    paid once per reach), per reach the totals over the reaches."""
    periods = sum(a.periods for a in reaches)
    dt_ms = reaches[0].dt_ms if reaches else float("nan")
    n = len(reaches)
    totals = {
        "input_spikes": sum(a.input_spikes for a in reaches),
        "output_spikes": sum(a.output_spikes for a in reaches),
        "spikes": sum(a.spikes for a in reaches),
        "synaptic_events": sum(a.synaptic_events for a in reaches),
    }
    return {
        "per_control_period": {k: v / periods if periods else float("nan") for k, v in totals.items()},
        "per_reach": {k: v / n if n else float("nan") for k, v in totals.items()},
        "control_periods_per_reach": periods / n if n else float("nan"),
        "simulated_ms_per_reach": dt_ms * sum(a.steps for a in reaches) / n if n else float("nan"),
        "warmup_ms_per_reach": dt_ms * sum(a.warmup_steps for a in reaches) / n if n else float("nan"),
    }
