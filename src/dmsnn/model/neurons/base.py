"""What a neuron model is to dmsnn: its parameters (units, ranges), its two state variables, I* and rest.

A model describes; the engines simulate. Every model has two state variables, ``v`` (membrane potential, mV)
and ``u`` (the model's second variable), five numbers per neuron for the kernels (:meth:`NeuronModel.kernel_params`)
and the update written as Brian2 statements, one binary operation each, so that the reference backend keeps the
IEEE order of the Numba kernel (:mod:`dmsnn.engine.brian2_backend`). The integration scheme is shared: per step
of ``dt``, ``substeps`` sub-steps of v, then one step of u, then threshold and reset (v <- reset value,
u <- u + jump); the Numba kernel of each model lives in :mod:`dmsnn.engine.kernels`.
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
    brian2_substep: ClassVar[str]  # one sub-step of v: reads v, u, cur, h and the parameters, ends with ``v = ...``
    brian2_u_step: ClassVar[str]  # one step of u: reads v, u, dt_step and the parameters, ends with ``u = ...``
    brian2_reset: ClassVar[str]  # the reset after a spike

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

    @abstractmethod
    def kernel_params(self) -> tuple[float, float, float, float]:
        """The four per-neuron numbers of the kernels: two the v and u updates read, then the reset value of v and
        the jump of u at a spike (the threshold is :attr:`spike_threshold`)."""
