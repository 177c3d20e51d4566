"""Network description: neurons, codes, STDP rules, inhibition, bundles, weights, and the trained model that holds
them (no simulation here)."""

from .coding import DirectionCode, PopulationCode
from .inhibition import lateral_inhibition
from .network import Bundle, DriveSpec, InhibitionSpec, NetworkSpec, SynapseSpec, TimingSpec
from .neurons import IzhikevichParams, LifParams, NeuronModel
from .stdp import StdpRule

__all__ = [
    "Bundle",
    "DirectionCode",
    "DriveSpec",
    "InhibitionSpec",
    "IzhikevichParams",
    "LifParams",
    "NetworkSpec",
    "NeuronModel",
    "PopulationCode",
    "StdpRule",
    "SynapseSpec",
    "TimingSpec",
    "lateral_inhibition",
]
