"""Training: config → samples → network spec → STDP learning, with checkpoints."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from ..engine import Simulator, Weights
from ..model import DriveSpec, InhibitionSpec, IzhikevichParams, NetworkSpec, StdpRule, SynapseSpec, TimingSpec
from ..model.layouts import data_ranges, differential_map_bundles, theta_name, thetadot_name, xdot_name
from ..robots import Kinematics, make_robot
from .datasets import Samples, babbling_samples, paper_samples


def make_samples(cfg: Mapping[str, Any], robot: Kinematics, n: int, rng: np.random.Generator) -> Samples:
    """Draw ``n`` training samples with the scheme named by ``training.data``."""
    tr = cfg["training"]
    if tr["data"] == "paper":
        return paper_samples(robot, n, rng, tr["speed_m_s"])
    bab = tr["babbling"]
    return babbling_samples(robot, n, rng, tuple(bab["kappa_range_rad_s"]), bab["sample_rate_hz"])


def bundle_ranges(cfg: Mapping[str, Any], robot: Kinematics, samples: Samples) -> dict[str, list[float]]:
    """Value range of every bundle: joint ranges for theta, config or data min/max for the velocities."""
    net = cfg["network"]
    ranges: dict[str, list[float]] = {}
    for k, r in enumerate(robot.joint_ranges_rad):
        ranges[theta_name(k)] = [float(r[0]), float(r[1])]
    xr = data_ranges(samples.xdot) if net["xdot_range"] == "data" else [net["xdot_range"]] * robot.task_dim
    for k, r in enumerate(xr):
        ranges[xdot_name(k)] = list(r)
    tr = data_ranges(samples.thetadot) if net["thetadot_range"] == "data" else [net["thetadot_range"]] * robot.n_joints
    for k, r in enumerate(tr):
        ranges[thetadot_name(k)] = list(r)
    return ranges


def build_spec(cfg: Mapping[str, Any], ranges: Mapping[str, list[float]], n_joints: int, task_dim: int) -> NetworkSpec:
    """The network description for a validated config and the bundle ranges."""
    net = cfg["network"]
    bundles = differential_map_bundles(
        [tuple(ranges[theta_name(k)]) for k in range(n_joints)],
        [tuple(ranges[xdot_name(k)]) for k in range(task_dim)],
        [tuple(ranges[thetadot_name(k)]) for k in range(n_joints)],
        net["neurons_per_bundle"],
        net["tuning_width_steps"],
        IzhikevichParams(**net["input_neuron"]),
        IzhikevichParams(**net["output_neuron"]),
    )
    return NetworkSpec(
        bundles,
        synapses=SynapseSpec(**net["synapses"]),
        stdp=StdpRule(**net["stdp"]),
        inhibition=InhibitionSpec(**net["inhibition"]),
        drive=DriveSpec(**net["drive"]),
        timing=TimingSpec(**net["timing"]),
    )


def sample_values(samples: Samples) -> dict[str, np.ndarray]:
    """Bundle name → column of training values."""
    out: dict[str, np.ndarray] = {}
    for k in range(samples.theta.shape[1]):
        out[theta_name(k)] = samples.theta[:, k]
        out[thetadot_name(k)] = samples.thetadot[:, k]
    for k in range(samples.xdot.shape[1]):
        out[xdot_name(k)] = samples.xdot[:, k]
    return out


@dataclass
class TrainedModel:
    """A trained DMSNN: the validated config, bundle ranges, weights and provenance."""

    config: dict[str, Any]
    ranges: dict[str, list[float]]
    weights: Weights
    reference_speed_m_s: float
    iterations: int
    linear_map: np.ndarray  # least-squares theta_dot ≈ A xdot on the same data, shape (n_joints, task_dim)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def robot(self) -> Kinematics:
        return make_robot(self.config["robot"])

    @property
    def spec(self) -> NetworkSpec:
        r = self.robot
        return build_spec(self.config, self.ranges, r.n_joints, r.task_dim)


@dataclass
class TrainingRun:
    """Result of :func:`train`: the final model, checkpoint snapshots and timing."""

    model: TrainedModel
    checkpoints: list[tuple[int, Weights]]
    ms_per_iteration: float
    wall_s: float
    spike_counts: np.ndarray  # (iterations, n_neurons) spikes per neuron per iteration


def fit_linear_map(samples: Samples) -> np.ndarray:
    """Best theta-independent linear map theta_dot ≈ A xdot (least squares), shape (n_joints, task_dim)."""
    sol, *_ = np.linalg.lstsq(samples.xdot, samples.thetadot, rcond=None)
    return sol.T


def train(
    cfg: Mapping[str, Any],
    progress: bool = False,
    on_checkpoint: Callable[[int, TrainedModel], None] | None = None,
    extra_checkpoints: tuple[int, ...] = (),
) -> TrainingRun:
    """Train a DMSNN as the config says; snapshot weights every ``training.checkpoint_every`` iterations.

    The sample stream is drawn from ``numpy.random.default_rng(training.seed)``; the engine
    itself is deterministic, so a seed fixes the result bit for bit.
    """
    tr = cfg["training"]
    robot = make_robot(cfg["robot"])
    rng = np.random.default_rng(tr["seed"])
    n_iter = tr["iterations"]
    samples = make_samples(cfg, robot, n_iter, rng)
    ranges = bundle_ranges(cfg, robot, samples)
    spec = build_spec(cfg, ranges, robot.n_joints, robot.task_dim)
    values = sample_values(samples)
    sim = Simulator(spec)
    warm = {k: v[:1] for k, v in values.items()}
    Simulator(spec).train(np.concatenate([spec.input_currents(warm), spec.teacher_currents(warm)], axis=1), 1)  # JIT / cache load, untimed
    speed = float(np.median(np.linalg.norm(samples.xdot, axis=1)))
    linear = fit_linear_map(samples)
    every = tr["checkpoint_every"]
    stops = sorted({*range(every, n_iter + 1, every), n_iter, *(k for k in extra_checkpoints if 0 < k <= n_iter)})
    steps = spec.timing.steps_per_iteration
    counts = np.zeros((n_iter, spec.n_neurons), dtype=np.int64)
    checkpoints: list[tuple[int, Weights]] = []
    done = 0
    t_sim = 0.0
    t0 = time.perf_counter()
    bar = tqdm(total=n_iter, desc="training", unit="it", disable=not progress, leave=False)
    for stop in stops:
        sl = slice(done, stop)
        batch_vals = {k: v[sl] for k, v in values.items()}
        ext = np.concatenate([spec.input_currents(batch_vals), spec.teacher_currents(batch_vals)], axis=1)
        t1 = time.perf_counter()
        counts[sl] = sim.train(ext, steps)
        t_sim += time.perf_counter() - t1
        done = stop
        bar.update(stop - bar.n)
        snapshot = sim.weights.copy()
        checkpoints.append((done, snapshot))
        if on_checkpoint is not None:
            on_checkpoint(done, TrainedModel(dict(cfg), ranges, snapshot, speed, done, linear))
    bar.close()
    meta = {"seed": tr["seed"], "n_neurons": spec.n_neurons, "data": tr["data"]}
    model = TrainedModel(dict(cfg), ranges, sim.weights.copy(), speed, n_iter, linear, meta)
    return TrainingRun(model, checkpoints, 1e3 * t_sim / n_iter, time.perf_counter() - t0, counts)
