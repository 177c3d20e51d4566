"""Shape servoing of the cable: babbling, target shapes, and the closed loop that drives the gripper to them.

The loop takes any controller with the package's Controller protocol, read as q = the gripper's pose (x, z, pitch;
m, m, rad) and v_desired = the desired feature velocity (features/s): ``reset(q)`` at the start of a trial and
``command(q, v_desired) -> qdot`` (m/s, m/s, rad/s) every step. The loop computes v_desired = -gain e / period from
the feature error e = s - s*, moves the gripper by qdot * period (each component clipped to ``max_step_m`` /
``max_step_rad``, then to the gripper box), and judges the shape by the contour, not the features: success is the
sensed centre line within ``success_rms_m`` RMS of the target's (arc-length matched points). A controller that also
has ``observe(q, features, time_s)`` (the :class:`~dmsnn.control.online_learning.Learner` protocol: Broyden's
estimate, the adapting network) is shown every reading, at the trial's clock: moves so far x ``period_s``; one
with ``carried_out(qdot)`` is told the pose velocity each move carried out after the limits (the adapting network
compares what it saw with that). A controller that reads the sensor itself (Broyden's first moves, the fd oracle's
probes) and loses the contour stops the trial as a lost contour, as the loop's own reading would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...control.observer import CableStep, ServoObserver
from ...errors import ConfigError, SensorError
from .geometry import contour_rms_m
from .plant import CablePlant
from .sensor import Sensor

STOP_SUCCESS = "success"
STOP_MAX_STEPS = "max_steps"
STOP_LOST_CONTOUR = "lost_contour"
STOP_SNAP = "snap"
STOP_NO_SETTLE = "no_settle"


@dataclass(frozen=True)
class ServoSettings:
    """The loop's budget and limits: at most ``max_steps`` gripper moves of at most ``max_step_m`` (each of x, z)
    and ``max_step_rad``; success below ``success_rms_m`` contour RMS; v_desired = -``gain`` e / ``period_s``."""

    max_steps: int = 150
    success_rms_m: float = 0.002
    max_step_m: float = 0.003
    max_step_rad: float = math.radians(3.0)
    gain: float = 0.5
    period_s: float = 0.1

    def __post_init__(self) -> None:
        checks = [
            ("max_steps", self.max_steps, 1, 100_000),
            ("success_rms_m", self.success_rms_m, 1e-5, 0.1),
            ("max_step_m", self.max_step_m, 1e-5, 0.05),
            ("max_step_rad", self.max_step_rad, 1e-5, 0.5),
            ("gain", self.gain, 1e-3, 2.0),
            ("period_s", self.period_s, 1e-4, 10.0),
        ]
        for name, value, lo, hi in checks:
            if not lo <= value <= hi:
                raise ConfigError(f"servo settings: {name} = {value} is out of its allowed range [{lo}, {hi}]")


@dataclass(frozen=True)
class ShapeTask:
    """A trial: start the gripper at ``start`` (m, m, rad) and reach ``target_points`` (n, 2), m, the shape
    recorded at ``target_pose``."""

    start: np.ndarray
    target_pose: np.ndarray
    target_points: np.ndarray


@dataclass
class TrialResult:
    """One trial: ``stop`` (success, max_steps, lost_contour, snap, no_settle), ``steps`` gripper moves,
    ``rms_m`` the sensed contour's RMS to the target after each move (index 0: at the start; also after a move that
    snapped or did not settle, which then stops the trial unless it succeeded), ``poses`` the gripper's pose at each
    (m, m, rad), and ``sim_steps`` simulation steps in all. A lost contour leaves one entry fewer (none when the
    start itself is not seen whole: ``final_rms_m`` is then NaN)."""

    stop: str
    steps: int
    rms_m: list[float] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)
    sim_steps: int = 0

    @property
    def success(self) -> bool:
        return self.stop == STOP_SUCCESS

    @property
    def final_rms_m(self) -> float:
        return self.rms_m[-1] if self.rms_m else math.nan


def random_poses(plant: CablePlant, n: int, seed: int) -> np.ndarray:
    """``n`` poses drawn uniformly in the gripper box with ``seed``: (n, 3), m, m, rad."""
    rng = np.random.default_rng(seed)
    return rng.uniform(plant.lo, plant.hi, size=(n, 3))


DRAWS_PER_TASK = 25
"""The most start / target pairs :func:`make_tasks` draws per task asked for: about one random pair in four is far at
the default threshold, and few targets are shapes the camera cannot see whole, so 25 per task fails only when the
threshold is set out of reach of the box."""


def make_tasks(plant: CablePlant, sensor: Sensor, n: int, seed: int, min_start_rms_m: float = 0.0) -> list[ShapeTask]:
    """``n`` tasks drawn with ``seed``: a start pose and a target pose each uniform in the box, the target's shape
    recorded from the canonical reset (so every target is reachable); the plant is left reset.

    A pair whose target shape the sensor cannot see whole (the cable crossing itself in the image, say) is passed
    over: it is no target. With ``min_start_rms_m`` > 0 (m) only the pairs whose start shape (sensed at the canonical
    reset to the start pose, as the trial's first reading) is at least that contour RMS from the target's are kept.
    Either way pairs are kept in draw order from the same stream, so the random set's pairs are the stream's first
    seen ones. ConfigError when fewer than ``n`` are found in :data:`DRAWS_PER_TASK` · ``n`` pairs."""
    far = min_start_rms_m > 0.0
    pairs = random_poses(plant, 2 * n * DRAWS_PER_TASK, seed).reshape(-1, 2, 3)
    tasks: list[ShapeTask] = []
    for start, target in pairs:
        try:
            task = _task(plant, sensor, start, target)
            keep = not far or start_rms_m(plant, sensor, task) >= min_start_rms_m
        except SensorError:  # a target (or a far start, which must be seen to be judged) the camera cannot see whole
            continue
        if keep:
            tasks.append(task)
        if len(tasks) == n:
            break
    plant.reset()
    if len(tasks) < n:
        what = (
            f"start at least shape_servo.far_min_rms_mm = {1e3 * min_start_rms_m:g} mm from their target"
            if far
            else "have a target shape the sensor sees whole"
        )
        raise ConfigError(
            f"only {len(tasks)} of the {len(pairs)} pairs drawn with seed {seed} {what}, fewer than the {n} targets "
            "asked for" + ("; lower it" if far else "")
        )
    return tasks


def _task(plant: CablePlant, sensor: Sensor, start: np.ndarray, target: np.ndarray) -> ShapeTask:
    """The task from ``start`` to the shape sensed at ``target`` (both m, m, rad) after the canonical reset."""
    plant.reset(target)
    return ShapeTask(start, target, sensor.read().points_m)


def start_rms_m(plant: CablePlant, sensor: Sensor, task: ShapeTask) -> float:
    """The contour RMS (m) of ``task``'s start shape (sensed after the canonical reset to its start) to its target."""
    plant.reset(task.start)
    return contour_rms_m(sensor.read().points_m, task.target_points)


def clip_step(dr: np.ndarray, settings: ServoSettings) -> np.ndarray:
    """``dr`` (m, m, rad) with each of x, z within ``max_step_m`` and pitch within ``max_step_rad``."""
    limit = np.array([settings.max_step_m, settings.max_step_m, settings.max_step_rad])
    return np.clip(dr, -limit, limit)


def shape_servo_trial(
    plant: CablePlant,
    sensor: Sensor,
    controller: Any,
    target_points: np.ndarray,
    settings: ServoSettings | None = None,
    start: np.ndarray | None = None,
    observer: ServoObserver | None = None,
    index: int = 0,
) -> TrialResult:
    """Servo the cable from the canonical state at ``start`` (default: home) to the shape ``target_points`` (n, 2),
    m, with ``controller`` (Controller protocol); the target's features are ``sensor.features(target_points)``.
    ``observer``: shown every reading (:class:`~dmsnn.control.observer.CableStep`) and the trial, ``index`` the
    protocol's task index."""
    s = settings if settings is not None else ServoSettings()
    target_features = sensor.features(target_points)
    report = plant.reset(start)
    result = TrialResult(STOP_MAX_STEPS, 0, sim_steps=report.steps)
    plant_stop = None  # the last move's snap or failed settle, a stop once its shape is recorded
    try:
        controller.reset(plant.pose)
    except SensorError:  # a controller that reads the sensor itself (Broyden's first moves) lost the contour
        plant.reset(start)
        plant_stop = STOP_LOST_CONTOUR
    observe = getattr(controller, "observe", None)
    carried_out = getattr(controller, "carried_out", None)
    if observer is not None:
        observer.trial_started(controller, index)
    for step in range(s.max_steps + 1):
        try:
            reading = sensor.read()
        except SensorError:
            result.stop = STOP_LOST_CONTOUR
            break
        result.poses.append(plant.pose)
        result.rms_m.append(contour_rms_m(reading.points_m, target_points))
        if observe is not None:
            observe(plant.pose, reading.features, result.steps * s.period_s)
        seen = (step, result.steps * s.period_s, plant.pose)
        shape = {"contour_m": reading.points_m, "target_m": target_points, "rms_m": result.rms_m[-1]}
        if result.rms_m[-1] < s.success_rms_m:
            result.stop = STOP_SUCCESS
        elif plant_stop is not None:
            result.stop = plant_stop
        if result.success or plant_stop is not None or step == s.max_steps:
            if observer is not None:
                observer.step(CableStep(*seen, None, None, None, **shape))
            break
        error = reading.features - target_features
        v_desired = -s.gain * error / s.period_s
        try:
            qdot = np.asarray(controller.command(plant.pose, v_desired), dtype=float)
        except SensorError:  # its own probes (the fd oracle's) lost the contour
            result.stop = STOP_LOST_CONTOUR
            break
        if qdot.shape != (3,) or not np.all(np.isfinite(qdot)):
            raise SensorError(f"controller {getattr(controller, 'name', '?')!r} returned {qdot!r}; 3 finite numbers")
        move = clip_step(qdot * s.period_s, s)
        if observer is not None:
            observer.step(CableStep(*seen, v_desired, qdot, move / s.period_s, **shape))
        if carried_out is not None:
            carried_out(move / s.period_s)
        report = plant.command(move)
        result.steps += 1
        result.sim_steps += report.steps
        if report.snapped:
            plant_stop = STOP_SNAP
        elif not report.converged:
            plant_stop = STOP_NO_SETTLE
    if observer is not None:
        observer.trial_ended(result)
    return result


@dataclass(frozen=True)
class Babble:
    """Babbling samples: ``pose`` (K, 3) and ``features`` (K, d) before each move, ``dpose`` (K, 3) and
    ``dfeatures`` (K, d) over it; ``dropped``: moves left out for a snap, a failed settle or a lost contour."""

    pose: np.ndarray
    features: np.ndarray
    dpose: np.ndarray
    dfeatures: np.ndarray
    dropped: int


def babble(
    plant: CablePlant,
    sensor: Sensor,
    n_samples: int,
    seed: int,
    step: tuple[float, float, float] = (0.003, 0.003, math.radians(3.0)),
    speed_fraction: tuple[float, float] = (0.2, 1.0),
) -> Babble:
    """Motor babbling in the gripper box, as the paper babbles in joint space: moves toward a random pose (uniform in
    the box), each at most ``step`` (m, m, rad) times a speed fraction drawn per pose in ``speed_fraction``, a new
    pose once it is reached; recorded from the reset state until ``n_samples`` good moves are kept.

    Toward random poses, not a random walk: a walk of small moves from the reset state stays near it (measured
    over 3000 moves: no sample in the top tenth of the pitch range), and the network's cells that no sample
    reaches stay silent. A move that snaps, does not settle or loses the contour is dropped, and the plant is reset
    (back to the canonical branch of the bistable cable)."""
    rng = np.random.default_rng(seed)
    limit = np.asarray(step, dtype=float)
    plant.reset()
    before = sensor.read().features
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    dropped = 0
    goal, reach = None, limit
    while len(rows) < n_samples:
        pose = plant.pose
        if goal is None or np.all(np.abs(goal - pose) < 0.5 * reach):
            goal, reach = rng.uniform(plant.lo, plant.hi), limit * rng.uniform(*speed_fraction)
        report = plant.command(np.clip(goal - pose, -reach, reach))
        try:
            after = sensor.read().features
        except SensorError:
            after = None
        if report.snapped or not report.converged or after is None:
            dropped += 1
            plant.reset()
            before = sensor.read().features
            goal = None
            continue
        rows.append((pose, before, plant.pose - pose, after - before))
        before = after
    pose, features, dpose, dfeatures = (np.array(c) for c in zip(*rows))
    return Babble(pose, features, dpose, dfeatures, dropped)
