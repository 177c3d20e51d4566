"""Training: config → samples → network spec → STDP learning, with checkpoints."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from ..engine import Raster, Simulator, SpikeMonitor, Weights, simulator_for
from ..errors import ConfigError
from ..model import NetworkSpec
from ..model.from_config import build_spec, differential_map_layout
from ..model.layouts import Layout, Task, data_ranges
from ..robots import Kinematics, make_robot
from .datasets import Samples, babbling_samples, paper_samples


def make_samples(
    cfg: Mapping[str, Any], robot: Kinematics, n: int, rng: np.random.Generator, progress: bool = False
) -> Samples:
    """Draw ``n`` training samples with the scheme named by ``training.data`` (``progress``: a bar on stderr)."""
    tr = cfg["training"]
    if tr["data"] == "paper":
        return paper_samples(robot, n, rng, tr["speed_m_s"], progress)
    bab = tr["babbling"]
    return babbling_samples(robot, n, rng, tuple(bab["kappa_range_rad_s"]), bab["sample_rate_hz"], progress=progress)


def bundle_ranges(cfg: Mapping[str, Any], joint_ranges_rad: np.ndarray, samples: Samples) -> dict[str, list[float]]:
    """Value range of every bundle variable: joint ranges for theta, config or data min/max for the velocities."""
    net = cfg["network"]
    n_joints, task_dim = samples.theta.shape[1], samples.xdot.shape[1]
    task = Task.differential_map(n_joints, task_dim)
    xr = data_ranges(samples.xdot) if net["xdot_range"] == "data" else [net["xdot_range"]] * task_dim
    tr = data_ranges(samples.thetadot) if net["thetadot_range"] == "data" else [net["thetadot_range"]] * n_joints
    named = zip(task.scalars + task.velocity_names + task.outputs, [*joint_ranges_rad, *xr, *tr])
    return {name: [float(r[0]), float(r[1])] for name, r in named}


@dataclass
class TrainedModel:
    """A trained DMSNN: the validated config, bundle ranges, weights and provenance."""

    config: dict[str, Any]
    ranges: dict[str, list[float]]
    weights: Weights
    reference_speed_m_s: float
    iterations: int
    linear_map: np.ndarray  # least-squares theta_dot ≈ A xdot on the same data, shape (n_joints, task_dim)
    xdot_transform: np.ndarray  # the xdot bundles code z = T xdot, shape (task_dim, task_dim); identity unless whitened
    meta: dict[str, Any] = field(default_factory=dict)
    robot_object: Kinematics | None = field(default=None, repr=False)  # a robot given to train(); not saved

    @property
    def robot(self) -> Kinematics:
        """The robot the model was trained on: the one given to :func:`train`, else the config's ``[robot]``."""
        if self.robot_object is not None:
            return self.robot_object
        if "custom_robot" in self.meta:
            raise ConfigError(
                f"this model was trained on a custom robot ({self.meta['custom_robot']}) that its config "
                f"does not describe; "
                "attach it first: model.attach_robot(robot) (the command line cannot servo it)"
            )
        return make_robot(self.config["robot"])

    def attach_robot(self, robot: Kinematics) -> TrainedModel:
        """Use ``robot`` for servoing (e.g. after loading a model trained on a custom robot); returns self."""
        if (robot.n_joints, robot.task_dim) != (self.n_joints, self.task_dim):
            raise ConfigError(
                f"robot has {robot.n_joints} joints and task dimension {robot.task_dim}; "
                f"the model was trained for {self.n_joints} and {self.task_dim}"
            )
        self.robot_object = robot
        return self

    @property
    def n_joints(self) -> int:
        return int(self.linear_map.shape[0])

    @property
    def task_dim(self) -> int:
        return int(self.linear_map.shape[1])

    @property
    def layout(self) -> Layout:
        """The input layout of ``config["network"]["layout"]`` for this model's dimensions."""
        return differential_map_layout(self.config, self.n_joints, self.task_dim)

    @property
    def spec(self) -> NetworkSpec:
        return build_spec(self.config, self.ranges, self.n_joints, self.task_dim)


@dataclass
class TrainingRun:
    """Result of :func:`train`: the final model, checkpoint snapshots and timing."""

    model: TrainedModel
    checkpoints: list[tuple[int, Weights]]
    ms_per_iteration: float
    wall_s: float
    spike_counts: np.ndarray  # (iterations, n_neurons) spikes per neuron per iteration
    raster: Raster | None = None  # what the monitor passed to train() recorded (absolute steps)


MAX_TRAINING_BYTES = 4 * 2**30


def check_training_size(cfg: Mapping[str, Any], n_joints: int, task_dim: int) -> None:
    """Refuse, before any sample is drawn, a run whose per-iteration arrays would exceed :data:`MAX_TRAINING_BYTES`.

    Training keeps a spike count per neuron and iteration, a few copies of the samples, and the
    external currents of one checkpoint interval.
    """
    tr = cfg["training"]
    layout = differential_map_layout(cfg, n_joints, task_dim)
    n_neurons = (
        type(layout).n_input_neurons(type(layout).settings(cfg["network"]), layout.task)
        + n_joints * cfg["network"]["neurons_per_bundle"]
    )
    per_iteration = 8 * (n_neurons + 4 * (2 * n_joints + task_dim))
    need = tr["iterations"] * per_iteration + min(tr["checkpoint_every"], tr["iterations"]) * 16 * n_neurons
    if need > MAX_TRAINING_BYTES:
        raise ConfigError(
            f"training.iterations = {tr['iterations']} (checkpoint_every {tr['checkpoint_every']}) with {n_neurons} "
            f"neurons would need {need / 2**30:.1f} GiB (limit {MAX_TRAINING_BYTES / 2**30:.0f} GiB)"
        )


def cycled(samples: Samples, n: int) -> Samples:
    """Exactly ``n`` samples: the first ``n``, repeating the stream from the start if it is shorter."""
    idx = np.arange(n) % len(samples)
    return Samples(samples.theta[idx], samples.xdot[idx], samples.thetadot[idx])


def conditioned(layout: Layout, samples: Samples, n: int) -> Samples:
    """``samples`` scaled as ``layout`` presents them (:meth:`Layout.speed_gain`), cycled back to ``n`` if any
    were dropped."""
    gain = layout.speed_gain(samples.xdot)
    if gain is None:
        return samples
    keep = gain > 0
    g = gain[keep, None]
    return cycled(Samples(samples.theta[keep], samples.xdot[keep] * g, samples.thetadot[keep] * g), n)


def mirrored(samples: Samples, rng: np.random.Generator) -> Samples:
    """Flip the sign of xdot and theta_dot on a random half of the samples.

    The differential map is odd in the velocity at every posture (theta_dot = J# xdot), so
    a flipped sample is as true as the original; flipping removes the posture-dependent mean
    E[theta_dot | theta] that bounded babbling has near the joint limits (there every move
    points inward) and that the separate theta bundles would otherwise learn as a drift.
    """
    sign = np.where(rng.random(len(samples)) < 0.5, -1.0, 1.0)[:, None]
    return Samples(samples.theta, samples.xdot * sign, samples.thetadot * sign)


def whitening_transform(xdot: np.ndarray) -> np.ndarray:
    """Symmetric (ZCA) whitening T of the task velocities, scaled to keep their RMS speed.

    Each xdot bundle can only learn its marginal relation E[theta_dot | xdot_k]; the network
    adds these over bundles, which equals the joint relation only when the xdot components
    are uncorrelated. Joint-space babbling makes them correlated (on the UR3 the image-x and
    depth velocities, corr ≈ 0.4). T = s M^(-1/2), M = E[xdot xdot^T] (the second moment: the
    map has no offset), makes T M T^T = s^2 I; the symmetric root is the decorrelating
    transform closest to the identity, so bundle k still codes mostly axis k; s^2 = trace(M)/n
    keeps the coded values in m/s at the data's RMS scale. Computed from the babbling data
    only: no kinematic model enters.
    """
    moment = xdot.T @ xdot / len(xdot)
    ev, vec = np.linalg.eigh(moment)
    if not ev[0] > 1e-12 * ev[-1]:
        raise ValueError(
            f"network.xdot_whitening needs task velocities along every axis; the data's second moment has "
            f"eigenvalues {ev.tolist()} (m/s)^2 (an axis the babbling never moves)"
        )
    return np.sqrt(ev.mean()) * (vec / np.sqrt(ev)) @ vec.T


def fit_linear_map(samples: Samples) -> np.ndarray:
    """Best theta-independent linear map theta_dot ≈ A xdot (least squares), shape (n_joints, task_dim)."""
    sol, *_ = np.linalg.lstsq(samples.xdot, samples.thetadot, rcond=None)
    return sol.T


@dataclass
class Learned:
    """Result of :func:`learn`: the simulator after training, per-iteration spike counts, snapshots, engine time."""

    sim: Simulator
    spike_counts: np.ndarray  # (iterations, n_neurons)
    checkpoints: list[tuple[int, Weights]]
    engine_s: float


def learn(
    spec: NetworkSpec,
    values: Mapping[str, np.ndarray],
    stops: list[int],
    on_stop: Callable[[int, Weights], None] | None = None,
    progress: bool = False,
    engine: Mapping[str, Any] | None = None,
    monitor: SpikeMonitor | None = None,
) -> Learned:
    """STDP training of any network on a stream of bundle values (one row = one iteration).

    ``values[name]`` holds the per-iteration values of every input and output bundle
    (outputs are taught); weights are snapshotted at each iteration count in ``stops``
    (the last must equal the stream length). ``engine``: a config's ``[engine]`` table
    (None: the default backend); ``monitor`` records the spikes it wants.
    """
    n_iter = len(next(iter(values.values())))
    if not stops or stops[-1] != n_iter:
        raise ValueError(f"the last stop must be the number of iterations ({n_iter}), got {stops[-1:]}")
    steps = spec.timing.steps_per_iteration

    def currents(sl: slice) -> np.ndarray:
        vals = {k: v[sl] for k, v in values.items()}
        return np.concatenate([spec.input_currents(vals), spec.teacher_currents(vals)], axis=1)

    sim = simulator_for(engine or {"backend": "numba"}, spec, monitor=monitor)
    sim.compile()  # JIT compile / cache load, kept out of the timing
    counts = np.zeros((n_iter, spec.n_neurons), dtype=np.int64)
    checkpoints: list[tuple[int, Weights]] = []
    done, engine_s = 0, 0.0
    with tqdm(total=n_iter, desc="training", unit="it", disable=not progress, leave=False) as bar:
        for stop in stops:
            ext = currents(slice(done, stop))
            t1 = time.perf_counter()
            counts[done:stop] = sim.train(ext, steps)
            engine_s += time.perf_counter() - t1
            bar.update(stop - done)
            done = stop
            snapshot = sim.weights.copy()
            checkpoints.append((done, snapshot))
            if on_stop is not None:
                on_stop(done, snapshot)
    return Learned(sim, counts, checkpoints, engine_s)


def train(
    cfg: Mapping[str, Any],
    progress: bool = False,
    on_checkpoint: Callable[[int, TrainedModel], None] | None = None,
    robot: Kinematics | None = None,
    monitor: SpikeMonitor | None = None,
) -> TrainingRun:
    """Train a DMSNN as the config says, on samples drawn by ``training.data`` from the config's robot.

    ``robot``: any :class:`~dmsnn.robots.Kinematics` object instead of the config's ``[robot]``;
    the model then records it as a custom robot and servos it only once it is attached
    (:meth:`TrainedModel.attach_robot`; it is attached to the returned models). The sample
    stream is drawn from ``numpy.random.default_rng(training.seed)``; the engine itself is
    deterministic, so a seed fixes the result bit for bit. ``monitor``: a
    :class:`~dmsnn.engine.SpikeMonitor` for the training spikes (in ``TrainingRun.raster``).
    """
    custom = robot is not None
    robot = robot if custom else make_robot(cfg["robot"])
    check_training_size(cfg, robot.n_joints, robot.task_dim)
    rng = np.random.default_rng(cfg["training"]["seed"])
    samples = make_samples(cfg, robot, cfg["training"]["iterations"], rng, progress)
    return train_samples(
        cfg, robot.joint_ranges_rad, samples, progress, on_checkpoint, robot if custom else None, monitor
    )


@dataclass
class Prepared:
    """What training presents to the network: the layout, its spec, the samples as coded, and the data's transforms."""

    layout: Layout
    spec: NetworkSpec
    samples: Samples  # as the bundles code them: whitened xdot, conditioned by the layout
    ranges: dict[str, list[float]]
    xdot_transform: np.ndarray
    linear_map: np.ndarray
    reference_speed_m_s: float

    @property
    def values(self) -> dict[str, np.ndarray]:
        """Bundle name → per-iteration values (inputs and taught outputs)."""
        return self.layout.values(self.samples.theta, self.samples.xdot, self.samples.thetadot)


def prepare(cfg: Mapping[str, Any], joint_ranges_rad: np.ndarray, samples: Samples) -> Prepared:
    """Samples → the stream of ``training.iterations`` stimuli and the network that learns from it.

    Cycles the samples to the iteration count, mirrors them (``training.mirror_velocities``),
    fits the linear reference map, whitens xdot (``network.xdot_whitening``), lets the layout
    condition them, and builds the spec over the resulting value ranges.
    """
    tr = cfg["training"]
    n_iter = tr["iterations"]
    samples = cycled(samples, n_iter)
    if tr["mirror_velocities"]:
        samples = mirrored(samples, np.random.default_rng(tr["seed"] + 1))
    n_joints, task_dim = samples.theta.shape[1], samples.xdot.shape[1]
    layout = differential_map_layout(cfg, n_joints, task_dim)
    transform = whitening_transform(samples.xdot) if cfg["network"]["xdot_whitening"] else np.eye(task_dim)
    linear = fit_linear_map(samples)
    samples = Samples(samples.theta, samples.xdot @ transform.T, samples.thetadot)  # as the xdot bundles code it
    samples = conditioned(layout, samples, n_iter)
    ranges = bundle_ranges(cfg, joint_ranges_rad, samples)
    spec = build_spec(cfg, ranges, n_joints, task_dim)
    speed = float(np.median(np.linalg.norm(samples.xdot, axis=1)))
    return Prepared(layout, spec, samples, ranges, transform, linear, speed)


def train_samples(
    cfg: Mapping[str, Any],
    joint_ranges_rad: np.ndarray,
    samples: Samples,
    progress: bool = False,
    on_checkpoint: Callable[[int, TrainedModel], None] | None = None,
    custom_robot: Kinematics | None = None,
    monitor: SpikeMonitor | None = None,
) -> TrainingRun:
    """Train on given samples (e.g. recorded babbling), one per iteration, cycling if there are fewer
    samples than ``training.iterations``; weights are snapshotted every ``training.checkpoint_every``.
    ``custom_robot``: the robot the samples came from, when the config's ``[robot]`` does not describe it."""
    t0 = time.perf_counter()
    tr = cfg["training"]
    n_iter = tr["iterations"]
    check_training_size(cfg, samples.theta.shape[1], samples.xdot.shape[1])
    p = prepare(cfg, joint_ranges_rad, samples)
    every = tr["checkpoint_every"]
    stops = sorted({*range(every, n_iter + 1, every), n_iter})

    custom = {} if custom_robot is None else {"custom_robot": type(custom_robot).__name__}

    def model(weights: Weights, done: int, meta: dict[str, Any] | None = None) -> TrainedModel:
        return TrainedModel(
            dict(cfg),
            p.ranges,
            weights,
            p.reference_speed_m_s,
            done,
            p.linear_map,
            p.xdot_transform,
            {**(meta or {}), **custom},
            custom_robot,
        )

    def snapshot(done: int, weights: Weights) -> None:
        if on_checkpoint is not None:
            on_checkpoint(done, model(weights, done))

    res = learn(p.spec, p.values, stops, snapshot, progress, cfg["engine"], monitor)
    meta = {"seed": tr["seed"], "n_neurons": p.spec.n_neurons, "data": tr["data"], "layout": p.layout.name}
    final = model(res.sim.weights.copy(), n_iter, meta)
    raster = None if monitor is None else monitor.raster
    wall = time.perf_counter() - t0
    return TrainingRun(final, res.checkpoints, 1e3 * res.engine_s / n_iter, wall, res.spike_counts, raster)
