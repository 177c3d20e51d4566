"""What a neuron model is to dmsnn: its parameters (units, ranges), its two state variables, I* and rest.

A model describes; the backends simulate. Every model has two state variables, ``v`` (membrane potential, mV)
and ``u`` (the model's second variable). The integration scheme is shared: per step of ``dt``, ``substeps``
sub-steps of v, then one step of u, then threshold and reset. How each backend integrates a model is the
backend's own, registered by model class: the Numba kernels' loops in :mod:`dmsnn.engine.numba.neurons`, the
Brian2 statements in :mod:`dmsnn.engine.brian2.neurons`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True)
class Parameter:
    """One parameter of a neuron model: its config key, unit, allowed range and meaning."""

    name: str
    unit: str
    lo: float
    hi: float
    meaning: str
    lo_open: bool = False  # the range excludes lo


class NeuronModel(ABC):
    """A neuron model's parameters for one bundle (subclasses are frozen dataclasses with the fields of ``parameters``).

    ``model`` is the name the config uses (``network.input_neuron.model``). Currents are in the model's units, in
    which every drive of the network is a multiple of :attr:`bifurcation_current`."""

    model: ClassVar[str]
    parameters: ClassVar[tuple[Parameter, ...]]
    u_meaning: ClassVar[str]  # what the second state variable is

    @property
    @abstractmethod
    def bifurcation_current(self) -> float:
        """I*: the smallest constant current at which the neuron fires repetitively (model units)."""

    @property
    @abstractmethod
    def resting_state(self) -> tuple[float, float]:
        """(v, u) the neuron rests at without input."""

    @property
    @abstractmethod
    def spike_threshold(self) -> float:
        """v (mV) at which a spike is emitted and the state reset."""
