"""The training's checkpoints logged to a :class:`~.recording.Recording`: the learnt weights, one image per
output bundle.

At each checkpoint (every ``training.checkpoint_every`` iterations), on the ``step`` timeline at the number of
iterations done: ``weights/<output bundle>`` (a tensor, input neuron x output neuron of that bundle: the summed
excitatory + inhibitory weight, model current units) and ``weights/mean_abs`` (the mean |weight| over the
network, a curve of how far learning has come).
"""

from __future__ import annotations

import numpy as np

from ..trained import TrainedModel
from .recording import Recording


class TrainingLog:
    """An ``on_checkpoint(iterations, model)`` callback of the training (:data:`~dmsnn.worlds.base.Checkpoint`)
    logging each checkpoint's weights to ``recording``."""

    def __init__(self, recording: Recording) -> None:
        self.recording = recording
        self.rr = recording.rr

    def __call__(self, iterations: int, model: TrainedModel) -> None:
        rec, rr = self.recording, self.rr
        spec, net = model.spec, model.weights.net
        rec.at(iterations)
        start = 0
        for bundle in spec.outputs:
            block = net[:, start : start + bundle.size]
            rec.log(f"weights/{bundle.name}", rr.Tensor(block, dim_names=("input neuron", "output neuron")))
            start += bundle.size
        rec.log("weights/mean_abs", rr.Scalars(float(np.mean(np.abs(net)))))
