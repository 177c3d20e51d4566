"""Training data and STDP training of the differential map."""

from .datasets import Samples, babbling_samples, paper_samples
from .trainer import PostureRecord, TrainedModel, TrainingRun, build_spec, train

__all__ = [
    "PostureRecord",
    "Samples",
    "TrainedModel",
    "TrainingRun",
    "babbling_samples",
    "build_spec",
    "paper_samples",
    "train",
]
