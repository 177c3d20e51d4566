"""Training: settings → samples → network spec → STDP learning, with checkpoints."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..engine import Raster, Simulator, SpikeMonitor, Weights, simulator_for
from ..model import NetworkSpec
from ..model.layouts import Layout, Task, data_ranges
from ..model.presentation import Presentation
from ..progress import progress_bar
from ..robots import Kinematics, make_robot
from ..settings_tree import Settings
from ..trained import PostureRecord, TrainedModel
from .datasets import Samples, babbling_samples, cycled, paper_samples
from .memory import check_training_size, stream_batch_iterations
from .posture_metric import resolve_joint_scales
from .presentation_fit import fit_presentation


def make_samples(
    settings: Settings, robot: Kinematics, n: int, rng: np.random.Generator, progress: bool = False
) -> Samples:
    """Draw ``n`` training samples with the scheme named by ``training.data`` (``progress``: a bar on stderr), the
    postures as the layout asks (:meth:`Layout.training_edge_margin`)."""
    tr = settings.training
    margin = settings.layout_for(robot.n_joints, robot.task_dim).training_edge_margin()
    if tr.data == "paper":
        return paper_samples(robot, n, rng, tr.speed_m_s, progress, edge_margin=margin)
    bab = tr.babbling
    return babbling_samples(
        robot, n, rng, tuple(bab.kappa_range_rad_s), bab.sample_rate_hz, progress=progress, edge_margin=margin
    )


def bundle_ranges(settings: Settings, joint_ranges_rad: np.ndarray, samples: Samples) -> dict[str, list[float]]:
    """Value range of every bundle variable: joint ranges for theta, config or data min/max for the velocities."""
    net = settings.network
    n_joints, task_dim = samples.theta.shape[1], samples.xdot.shape[1]
    task = Task.differential_map(n_joints, task_dim)
    xr = data_ranges(samples.xdot) if net.xdot_range == "data" else [net.xdot_range] * task_dim
    tr = data_ranges(samples.thetadot) if net.thetadot_range == "data" else [net.thetadot_range] * n_joints
    named = zip(task.scalars + task.velocity_names + task.outputs, [*joint_ranges_rad, *xr, *tr])
    return {name: [float(r[0]), float(r[1])] for name, r in named}


@dataclass
class TrainingRun:
    """Result of :func:`train`: the final model, checkpoint snapshots and timing.

    ``checkpoints`` and ``spike_counts`` grow with the iteration count, so they are kept only
    when asked (``train(..., keep_checkpoints=True, record_spike_counts=True)``); else None.
    """

    model: TrainedModel
    checkpoints: list[tuple[int, Weights]] | None  # (iterations done, weights) at every checkpoint; None: not kept
    ms_per_iteration: float
    wall_s: float
    spike_counts: np.ndarray | None  # (iterations, n_neurons) spikes per neuron per iteration; None: not recorded
    raster: Raster | None = None  # what the monitor passed to train() recorded (absolute steps)


def mirrored(samples: Samples, rng: np.random.Generator) -> Samples:
    """Flip the sign of xdot and theta_dot on a random half of the samples.

    The differential map is odd in the velocity at every posture (theta_dot = J# xdot), so
    a flipped sample is as true as the original; flipping removes the posture-dependent mean
    E[theta_dot | theta] that bounded babbling has near the joint limits (there every move
    points inward) and that the separate theta bundles would otherwise learn as a drift.
    """
    sign = np.where(rng.random(len(samples)) < 0.5, -1.0, 1.0)[:, None]
    return Samples(samples.theta, samples.xdot * sign, samples.thetadot * sign)


def fit_linear_map(samples: Samples) -> np.ndarray:
    """Best theta-independent linear map theta_dot ≈ A xdot (least squares), shape (n_joints, task_dim)."""
    sol, *_ = np.linalg.lstsq(samples.xdot, samples.thetadot, rcond=None)
    return sol.T


@dataclass
class Learned:
    """Result of :func:`learn`: the simulator after training, per-iteration spike counts, snapshots, engine time."""

    sim: Simulator
    spike_counts: np.ndarray | None  # (iterations, n_neurons) with record_counts, else None
    checkpoints: list[tuple[int, Weights]] | None  # (iterations done, weights) at each stop with keep_checkpoints
    engine_s: float


def learn(
    spec: NetworkSpec,
    values: Mapping[str, np.ndarray],
    stops: list[int],
    on_stop: Callable[[int, Weights], None] | None = None,
    progress: bool = False,
    engine: Mapping[str, Any] | None = None,
    monitor: SpikeMonitor | None = None,
    *,
    record_counts: bool = False,
    keep_checkpoints: bool = False,
    batch_iterations: int | None = None,
) -> Learned:
    """STDP training of any network on a stream of bundle values (one row = one iteration).

    ``values[name]`` holds the per-iteration values of every input and output bundle
    (outputs are taught); at each iteration count in ``stops`` (the last must equal the
    stream length) a snapshot of the weights goes to ``on_stop`` (and is kept with
    ``keep_checkpoints``). ``engine``: a config's ``[engine]`` table (None: the default
    backend); ``monitor`` records the spikes it wants.

    The external currents are computed and run ``batch_iterations`` iterations at a time
    (None: :func:`stream_batch_iterations`, :data:`STREAM_BATCH_BYTES` of currents), so the
    memory does not grow with the stream; the engine carries its state across batches, so
    the result is the same bit for bit however the stream is cut. ``record_counts`` keeps
    the (iterations, n_neurons) spike counts (memory that does grow with the stream).
    """
    n_iter = len(next(iter(values.values())))
    if not stops or stops[-1] != n_iter:
        raise ValueError(f"the last stop must be the number of iterations ({n_iter}), got {stops[-1:]}")
    batch = stream_batch_iterations(spec.n_neurons) if batch_iterations is None else batch_iterations
    if isinstance(batch, bool) or int(batch) != batch or batch < 1:
        raise ValueError(f"batch_iterations must be an integer >= 1 or None, got {batch_iterations!r}")
    batch = int(batch)
    steps = spec.timing.steps_per_iteration

    def currents(start: int, stop: int) -> np.ndarray:
        vals = {k: v[start:stop] for k, v in values.items()}
        return np.concatenate([spec.input_currents(vals), spec.teacher_currents(vals)], axis=1)

    sim = simulator_for(engine or {"backend": "numba"}, spec, monitor=monitor)
    sim.compile()  # JIT compile / cache load, kept out of the timing
    counts = np.zeros((n_iter, spec.n_neurons), dtype=np.int64) if record_counts else None
    checkpoints: list[tuple[int, Weights]] | None = [] if keep_checkpoints else None
    done, engine_s = 0, 0.0
    with progress_bar(show=progress, desc="training", unit="it", total=n_iter) as bar:
        for stop in stops:
            while done < stop:
                end = min(stop, done + batch)
                ext = currents(done, end)
                t1 = time.perf_counter()
                batch_counts = sim.train(ext, steps)
                engine_s += time.perf_counter() - t1
                if counts is not None:
                    counts[done:end] = batch_counts
                del ext, batch_counts  # one batch alive at a time
                bar.update(end - done)
                done = end
            if on_stop is not None or checkpoints is not None:
                snapshot = sim.weights.copy()
                if checkpoints is not None:
                    checkpoints.append((done, snapshot))
                if on_stop is not None:
                    on_stop(done, snapshot)
                del snapshot
    return Learned(sim, counts, checkpoints, engine_s)


def train(
    settings: Settings,
    progress: bool = False,
    on_checkpoint: Callable[[int, TrainedModel], None] | None = None,
    robot: Kinematics | None = None,
    monitor: SpikeMonitor | None = None,
    *,
    record_spike_counts: bool = False,
    keep_checkpoints: bool = False,
) -> TrainingRun:
    """Train a DMSNN as ``settings`` say (:func:`~dmsnn.settings_tree.load_settings`), on samples drawn by
    ``training.data`` from their robot.

    ``robot``: any :class:`~dmsnn.robots.Kinematics` object instead of the config's ``[robot]``;
    the model then records it as a custom robot and servos it only once it is attached
    (:meth:`TrainedModel.attach_robot`; it is attached to the returned models). The sample
    stream is drawn from ``numpy.random.default_rng(training.seed)``; the engine itself is
    deterministic, so a seed fixes the result bit for bit. ``monitor``: a
    :class:`~dmsnn.engine.SpikeMonitor` for the training spikes (in ``TrainingRun.raster``).
    ``record_spike_counts`` / ``keep_checkpoints``: keep ``TrainingRun.spike_counts`` /
    ``TrainingRun.checkpoints`` (else None: both grow with ``training.iterations``). The model
    records the robot's forward kinematics at a few training postures (:class:`PostureRecord`).
    Refused (ConfigError) before any sample is drawn if its memory would exceed the limit
    (:func:`check_training_size`).
    """
    custom = robot is not None
    robot = robot if custom else make_robot(settings.robot)
    check_training_size(
        settings, robot.n_joints, robot.task_dim, record_spike_counts=record_spike_counts,
        keep_checkpoints=keep_checkpoints,
    )  # fmt: skip
    tr = settings.training
    samples = make_samples(settings, robot, tr.iterations, np.random.default_rng(tr.seed), progress)
    return train_samples(
        settings,
        robot.joint_ranges_rad,
        samples,
        progress,
        on_checkpoint,
        robot if custom else None,
        monitor,
        record_spike_counts=record_spike_counts,
        keep_checkpoints=keep_checkpoints,
        postures=PostureRecord.of(robot, samples.theta),
        robot_record=describe_robot(settings, robot.joint_ranges_rad, robot, custom=custom),
    )


def describe_robot(
    settings: Settings, joint_ranges_rad: np.ndarray, robot: Kinematics | None = None, custom: bool = True
) -> dict[str, Any]:
    """What a model records of the robot it was trained on (``meta["robot"]``): the settings' robot kind, or ``custom``
    and the class of a robot given to :func:`train`; the joint count and ranges (deg); and, for an arm read from a
    model file, the file, its SHA-256 and the joint names (``robot.record()``)."""
    given = robot is not None and custom
    out: dict[str, Any] = {
        "kind": f"custom: {type(robot).__name__}" if given else settings.robot["kind"],
        "n_joints": int(len(joint_ranges_rad)),
        "joint_ranges_deg": np.round(np.rad2deg(joint_ranges_rad), 6).tolist(),
    }
    record = getattr(robot, "record", None)
    return {**out, **record()} if callable(record) else out


@dataclass
class Prepared:
    """What training presents to the network: the settings as resolved from the data, the layout, its spec, the
    samples as coded, and the data's transforms."""

    settings: Settings  # with the settings the data decides (joint_scales) filled in: the model's
    layout: Layout
    spec: NetworkSpec
    samples: Samples  # as the bundles code them: whitened xdot, conditioned by the layout
    ranges: dict[str, list[float]]
    presentation: Presentation
    linear_map: np.ndarray

    @property
    def values(self) -> dict[str, np.ndarray]:
        """Bundle name → per-iteration values (inputs and taught outputs)."""
        return self.layout.values(self.samples.theta, self.samples.xdot, self.samples.thetadot)


def prepare(settings: Settings, joint_ranges_rad: np.ndarray, samples: Samples) -> Prepared:
    """Samples → the stream of ``training.iterations`` stimuli and the network that learns from it.

    Cycles the samples to the iteration count, mirrors them (``training.mirror_velocities``),
    fits the linear reference map and the presentation (:func:`~.presentation_fit.fit_presentation`: xdot whitened
    with ``network.xdot_whitening``, conditioned by the layout), and builds the spec over the resulting value
    ranges.
    """
    tr = settings.training
    n_iter = tr.iterations
    samples = cycled(samples, n_iter)
    if tr.mirror_velocities:
        samples = mirrored(samples, np.random.default_rng(tr.seed + 1))
    n_joints, task_dim = samples.theta.shape[1], samples.xdot.shape[1]
    settings = resolve_joint_scales(settings, samples, joint_ranges_rad)  # network.conjunctive.joint_scales "data"
    layout = settings.layout_for(n_joints, task_dim)
    linear = fit_linear_map(samples)
    dims = settings.coded_dim(n_joints, task_dim)
    net = settings.network
    presentation, samples = fit_presentation(layout, samples, n_iter, net.xdot_whitening, dims, net.xdot_basis, linear)
    ranges = bundle_ranges(settings, joint_ranges_rad, samples)
    spec = settings.spec_for(ranges, n_joints, task_dim)
    return Prepared(settings, layout, spec, samples, ranges, presentation, linear)


def train_samples(
    settings: Settings,
    joint_ranges_rad: np.ndarray,
    samples: Samples,
    progress: bool = False,
    on_checkpoint: Callable[[int, TrainedModel], None] | None = None,
    custom_robot: Kinematics | None = None,
    monitor: SpikeMonitor | None = None,
    *,
    record_spike_counts: bool = False,
    keep_checkpoints: bool = False,
    postures: PostureRecord | None = None,
    robot_record: dict[str, Any] | None = None,
) -> TrainingRun:
    """Train on given samples (e.g. recorded babbling), one per iteration, cycling if there are fewer
    samples than ``training.iterations``; weights are snapshotted every ``training.checkpoint_every``.
    ``custom_robot``: the robot the samples came from, when the config's ``[robot]`` does not describe it.
    ``postures``: the forward kinematics of that robot at some of the samples' postures, which the models
    record for :meth:`TrainedModel.attach_robot`; None (the default) records nothing, since recorded samples
    need not come with a kinematic model of their task space (a camera's image coordinates: the samples
    carry velocities, not positions), and the models then get the size check only.
    ``robot_record``: what the models' ``meta["robot"]`` records (default :func:`describe_robot` without the robot).
    ``record_spike_counts``, ``keep_checkpoints``: as in :func:`train`."""
    t0 = time.perf_counter()
    tr = settings.training
    n_iter = tr.iterations
    n_joints, task_dim = samples.theta.shape[1], samples.xdot.shape[1]
    check_training_size(
        settings, n_joints, task_dim, record_spike_counts=record_spike_counts, keep_checkpoints=keep_checkpoints,
        drawn=False,
    )  # fmt: skip
    if postures is not None and (postures.theta.shape[1:], postures.x.shape[1:]) != ((n_joints,), (task_dim,)):
        raise ValueError(
            f"postures must hold (k, {n_joints}) joint angles and (k, {task_dim}) positions, got "
            f"{postures.theta.shape} and {postures.x.shape}"
        )
    p = prepare(settings, joint_ranges_rad, samples)
    every = tr.checkpoint_every
    stops = sorted({*range(every, n_iter + 1, every), n_iter})

    custom = {} if custom_robot is None else {"custom_robot": type(custom_robot).__name__}

    def model(weights: Weights, done: int, meta: dict[str, Any] | None = None) -> TrainedModel:
        return TrainedModel(
            p.settings,
            p.ranges,
            weights,
            p.presentation.reference_speed_m_s,
            done,
            p.linear_map,
            p.presentation.xdot_transform,
            {**(meta or {}), **custom},
            custom_robot,
            postures,
        )

    def snapshot(done: int, weights: Weights) -> None:
        if on_checkpoint is not None:
            on_checkpoint(done, model(weights, done))

    res = learn(
        p.spec,
        p.values,
        stops,
        snapshot if on_checkpoint is not None else None,
        progress,
        settings.get("engine"),
        monitor,
        record_counts=record_spike_counts,
        keep_checkpoints=keep_checkpoints,
    )
    meta = {
        "seed": tr.seed,
        "n_neurons": p.spec.n_neurons,
        "data": tr.data,
        "layout": p.layout.name,
        "robot": robot_record if robot_record is not None else describe_robot(settings, joint_ranges_rad, custom_robot),
    }
    final = model(res.sim.weights.copy(), n_iter, meta)
    raster = None if monitor is None else monitor.raster
    wall = time.perf_counter() - t0
    return TrainingRun(final, res.checkpoints, 1e3 * res.engine_s / n_iter, wall, res.spike_counts, raster)
