"""Training data and STDP training of the differential map."""

from ..model.from_config import build_spec
from .datasets import Samples, babbling_samples, paper_samples
from .trainer import TrainingRun, train

__all__ = [
    "Samples",
    "TrainingRun",
    "babbling_samples",
    "build_spec",
    "paper_samples",
    "train",
]
