"""The plastic weights of a network: what training learns and a trained model keeps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network import NetworkSpec


@dataclass
class Weights:
    """Plastic input→output weights, shape (n_inputs, n_outputs) each (model current units)."""

    exc: np.ndarray
    inh: np.ndarray

    @classmethod
    def initial(cls, spec: NetworkSpec) -> Weights:
        shape = (spec.n_inputs, spec.n_outputs)
        return cls(np.full(shape, spec.synapses.initial_e), np.full(shape, spec.synapses.initial_i))

    def copy(self) -> Weights:
        return Weights(self.exc.copy(), self.inh.copy())

    @property
    def net(self) -> np.ndarray:
        """Summed excitatory + inhibitory weight of each pair."""
        return self.exc + self.inh
