"""The memory guard of training: the peak resident memory (RSS) a run will need, predicted from its settings before
anything is allocated, and the refusal of a run above :data:`MAX_TRAINING_BYTES` with what to change (docs/model.md,
Training memory). Also the batch size of the streamed external currents, which the prediction counts."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError
from ..model.layouts import Task
from ..settings_tree import Settings

# The peak resident memory (RSS) a training run may need; check_training_size refuses a run predicted above it.
MAX_TRAINING_BYTES = 4 * 2**30
# RSS of a fresh interpreter that has imported dmsnn, NumPy and Numba and loaded the compiled engine kernels, with a
# tiny network (measured: 1 iteration of planar2dof peaks at 218 MiB with Python 3.11, NumPy 2.x, Numba 0.6x on
# Linux x86-64; benchmarks/training_memory.py measures it again)
BASE_RSS_BYTES = 218 * 2**20
# learn() streams the external currents: at most this many bytes of them (iterations x neurons, float64) at a time
STREAM_BATCH_BYTES = 4 * 2**20
# The sample stream while the network learns: the drawn samples, the prepared (cycled, mirrored, whitened,
# conditioned) copy and the per-bundle values, as float64 copies of its 2 n_joints + task_dim columns (measured:
# 2.9-3.1 on planar2dof, both layouts)
SAMPLE_COPIES = 3.0
# Drawing the samples from the robot (train()) makes short-lived Python objects too: bytes per sample besides the
# arrays (measured on planar2dof and ur3-kinematic: paper 350-375, one small array per sample; babbling 520-550)
DRAW_BYTES_PER_SAMPLE = {"paper": 380, "babbling": 560}


def stream_batch_iterations(n_neurons: int, batch_bytes: int | None = None) -> int:
    """Iterations whose external currents (float64, one row of ``n_neurons`` each) fit in ``batch_bytes``
    (None: :data:`STREAM_BATCH_BYTES`); at least 1."""
    limit = STREAM_BATCH_BYTES if batch_bytes is None else batch_bytes
    return max(1, int(limit) // (8 * int(n_neurons)))


@dataclass(frozen=True)
class MemoryEstimate:
    """Predicted peak RSS of one training run (bytes), by what holds it; see :func:`training_memory`."""

    n_inputs: int
    n_outputs: int
    iterations: int
    batch_iterations: int
    base: int  # interpreter, libraries, compiled kernels (BASE_RSS_BYTES)
    network: int  # weights at their peak (5 arrays of n_inputs x n_outputs float64) and the neuron state
    currents: int  # one streamed batch: its external currents and the engine's spike counts of it
    samples: int  # the sample stream and its prepared copies while the network learns
    drawing: int  # the samples being drawn from the robot (before the network exists); 0 for given samples
    checkpoints: int  # kept weight snapshots (keep_checkpoints)
    spike_counts: int  # the (iterations, n_neurons) count matrix (record_spike_counts)

    @property
    def n_neurons(self) -> int:
        return self.n_inputs + self.n_outputs

    @property
    def learning(self) -> int:
        """What training holds while the network learns, above the base."""
        return self.samples + self.network + self.currents + self.checkpoints + self.spike_counts

    @property
    def total(self) -> int:
        """Predicted peak RSS: the base plus the larger of the drawing and the learning phase."""
        return self.base + max(self.drawing, self.learning)


def network_size(settings: Settings, n_joints: int, task_dim: int) -> tuple[int, int]:
    """(input neurons, output neurons) of the differential-map network ``settings`` describe, computed from the
    settings alone (no network is built)."""
    net = settings.get("network")
    layout = type(settings.layout_for(n_joints, task_dim))
    n_inputs = layout.n_input_neurons(
        layout.settings(net), Task.differential_map(n_joints, settings.coded_dim(n_joints, task_dim))
    )
    return int(n_inputs), int(n_joints * layout.output_size_of(net))


def training_memory(
    settings: Settings,
    n_joints: int,
    task_dim: int,
    *,
    record_spike_counts: bool = False,
    keep_checkpoints: bool = False,
    drawn: bool = True,
) -> MemoryEstimate:
    """Predict the peak RSS of training with ``settings`` (numba backend) from what it allocates, before anything is.

    Weights: the engine holds exc, inh and their sum (n_inputs x n_outputs float64 each) and
    briefly 5 such arrays (building the simulator, a checkpoint snapshot, the final model's
    copy); each kept checkpoint adds 2. The external currents are streamed in batches of
    :func:`stream_batch_iterations` (never more than a checkpoint interval): a batch of currents
    and the engine's two spike-count arrays of it. The samples: ``SAMPLE_COPIES`` float64 copies
    of the stream while learning; drawing them from the robot (``drawn``, :func:`train`) also
    makes short-lived Python objects, before the network exists. Not counted: a
    :class:`~dmsnn.engine.SpikeMonitor` (bounded by its ``until_step``) and whatever an
    ``on_checkpoint`` callback does (e.g. servo evaluations).
    """
    tr = settings.training
    n_inputs, n_outputs = network_size(settings, n_joints, task_dim)
    n_neurons = n_inputs + n_outputs
    n_iter, every = tr.iterations, tr.checkpoint_every
    n_stops = len({*range(every, n_iter + 1, every), n_iter})
    batch = min(stream_batch_iterations(n_neurons), every, n_iter)
    weights = 8 * n_inputs * n_outputs
    row = 8 * (2 * n_joints + task_dim)
    return MemoryEstimate(
        n_inputs=n_inputs,
        n_outputs=n_outputs,
        iterations=n_iter,
        batch_iterations=batch,
        base=BASE_RSS_BYTES,
        network=5 * weights + 8 * (16 * n_neurons + n_outputs**2),
        currents=3 * 8 * batch * n_neurons,
        samples=int(SAMPLE_COPIES * row * n_iter),
        drawing=(row + DRAW_BYTES_PER_SAMPLE[tr.data]) * n_iter if drawn else 0,
        checkpoints=2 * weights * n_stops if keep_checkpoints else 0,
        spike_counts=8 * n_iter * n_neurons if record_spike_counts else 0,
    )


def check_training_size(
    settings: Settings,
    n_joints: int,
    task_dim: int,
    *,
    record_spike_counts: bool = False,
    keep_checkpoints: bool = False,
    drawn: bool = True,
) -> MemoryEstimate:
    """Refuse (ConfigError), before any sample is drawn, a run whose predicted peak RSS exceeds
    :data:`MAX_TRAINING_BYTES`; returns the prediction (:func:`training_memory`).

    The error names the prediction, the limit and what to change, largest part first (those
    of at least a tenth of the need above the base): the network size keys (weights and
    currents), ``training.iterations`` (the sample stream), and ``training.checkpoint_every``
    or the keep/record flags when checkpoints or spike counts are kept.
    """
    est = training_memory(
        settings, n_joints, task_dim, record_spike_counts=record_spike_counts, keep_checkpoints=keep_checkpoints,
        drawn=drawn,
    )  # fmt: skip
    if est.total <= MAX_TRAINING_BYTES:
        return est
    tr = settings.training
    gib = 2**30
    sizes = " / ".join(type(settings.layout_for(n_joints, task_dim)).size_keys)
    parts = [
        (est.network + est.currents, f"network {(est.network + est.currents) / gib:.1f} GiB ({est.n_inputs} inputs x "
         f"{est.n_outputs} outputs; lower {sizes})"),
        (max(est.samples, est.drawing), f"samples {max(est.samples, est.drawing) / gib:.1f} GiB (lower "
         "training.iterations)"),
        (est.checkpoints, f"kept checkpoints {est.checkpoints / gib:.1f} GiB (raise training.checkpoint_every, or "
         "keep_checkpoints=False)"),
        (est.spike_counts, f"spike counts {est.spike_counts / gib:.1f} GiB (record_spike_counts=False)"),
    ]  # fmt: skip
    named = [text for size, text in sorted(parts, key=lambda p: -p[0]) if size >= 0.1 * (est.total - est.base)]
    raise ConfigError(
        f"training.iterations = {tr.iterations} (checkpoint_every {tr.checkpoint_every}) with {est.n_neurons} "
        f"neurons would need {est.total / gib:.1f} GiB at peak (limit {MAX_TRAINING_BYTES / gib:.0f} GiB): "
        + "; ".join(named)
    )
