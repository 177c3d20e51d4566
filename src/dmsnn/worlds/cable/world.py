"""The cable world the commands see (``world.kind = "cable"``): babble the gripper, train on the shape's feature
velocities, servo shapes with the DMSNN or a baseline (docs/shape.md).

The network's "joints" are the gripper's pose (x, z, pitch; m, m, rad), its task velocities the features' (their
unit per s: m/s for the Fourier coefficients and the points); a training sample is one babbling move over
``shape_servo.period_s``. The controllers are the trained network (``dmsnn``; ``dmsnn-adapting`` learns online, with
the model's ``[control.online_learning]``, its weights carried from trial to trial of a run), the least-squares map
of the same babbling (``linear``), Broyden's estimate from three exploratory moves (``broyden``) and the
finite-difference Jacobian, an oracle that probes a saved copy of the simulation at every step (``fd-jacobian``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ...config import SHAPE_CONTROLLERS, load_config
from ...control.controllers import Controller, LinearMapController
from ...control.observer import ServoObserver
from ...control.online_learning import dmsnn_controller
from ...errors import ConfigError, DmsnnError
from ...model.trained import TrainedModel
from ...progress import progress_bar
from ...settings import ShapeServo, section
from ...training.datasets import Samples
from ...training.trainer import TrainingRun, train_samples
from ..base import Checkpoint, Log, ServoRequest
from .baselines import BroydenController, FdJacobianController, fd_jacobian, plant_probe
from .camera import CableCamera
from .dataset import load_babbling, save_babbling
from .features import FourierFeatures, PointFeatures
from .film import FilmingSensor
from .plant import CablePlant
from .sensor import Sensor, TruthSensor, VisionSensor
from .shape_servo import Babble, ServoSettings, ShapeTask, TrialResult, babble, make_tasks, shape_servo_trial
from .spec import CableSpec

Features = FourierFeatures | PointFeatures


def shape_features(settings: ShapeServo) -> Features:
    """The feature map of ``[shape_servo]``."""
    if settings.features == "fourier":
        if settings.harmonics + 1 > settings.points:
            raise ConfigError(
                f"shape_servo.harmonics = {settings.harmonics} needs at least {settings.harmonics + 1} centre-line "
                f"points; shape_servo.points = {settings.points}"
            )
        return FourierFeatures(settings.harmonics)
    return PointFeatures()


def with_cable(cfg: Mapping[str, Any], source: str | Path) -> dict[str, Any]:
    """A cable model's config ``cfg`` with the ``[cable]`` table (object and camera) of ``source``, a preset name or
    TOML file: what ``dmsnn servo --cable`` servoes. The rest (sensor, features, protocol, the network's online
    learning) stays the model's. ConfigError if either is not a cable config, or if the gripper box differs from
    the model's (its pose bundles span the box it was trained in)."""
    kind = cfg["world"]["kind"]
    if kind != "cable":
        raise ConfigError(f'--cable applies to cable models (world.kind = "cable"); this model\'s is {kind!r}')
    other = load_config(source)
    if other["world"]["kind"] != "cable":
        raise ConfigError(f'--cable {source}: its world.kind is {other["world"]["kind"]!r}; it must be "cable"')
    spec, trained = CableSpec.from_mapping(other["cable"]), CableSpec.from_mapping(cfg["cable"])
    for key in ("x_range_m", "z_range_m", "pitch_range_rad"):
        if getattr(spec, key) != getattr(trained, key):
            raise ConfigError(
                f"--cable {source}: cable.{key} = {list(getattr(spec, key))} must equal the model's "
                f"{list(getattr(trained, key))} (the network's pose bundles span the gripper box it was trained in)"
            )
    return {**cfg, "cable": dict(other["cable"])}


def servo_settings(settings: ShapeServo) -> ServoSettings:
    """The loop's settings in SI units."""
    return ServoSettings(
        max_steps=settings.max_steps,
        success_rms_m=settings.success_rms_mm / 1e3,
        max_step_m=settings.max_step_mm / 1e3,
        max_step_rad=math.radians(settings.max_step_deg),
        gain=settings.gain,
        period_s=settings.period_s,
    )


def babbling_samples(data: Babble, period_s: float) -> Samples:
    """Training samples of a babbling run: pose, feature velocity (per s), pose velocity (per s)."""
    return Samples(data.pose, data.dfeatures / period_s, data.dpose / period_s)


def _unknown_controller(name: str) -> ConfigError:
    """The refusal of a controller this world does not have (:data:`~dmsnn.config.SHAPE_CONTROLLERS`)."""
    return ConfigError(f"--controller for a cable model must be one of {list(SHAPE_CONTROLLERS)}, got {name!r}")


def _median_mm(rms_m: list[float]) -> float:
    """The median (mm) of the trials' final contour RMS that were seen (a trial whose start was never seen whole has
    none); NaN when none was."""
    seen = [1e3 * r for r in rms_m if math.isfinite(r)]
    return float(np.median(seen)) if seen else math.nan


def summarize(name: str, trials: list[TrialResult]) -> dict[str, Any]:
    """The JSON of ``dmsnn servo`` for a cable model: success rate, median final contour RMS (mm), median steps of
    the successful trials, and one row per trial."""
    ok = [t for t in trials if t.success]
    return {
        "controller": name,
        "success_rate": len(ok) / len(trials),
        "n_targets": len(trials),
        "final_contour_rms_mm": _median_mm([t.final_rms_m for t in trials]),
        "median_steps": float(np.median([t.steps for t in ok])) if ok else math.nan,
        "stops": {stop: sum(t.stop == stop for t in trials) for stop in sorted({t.stop for t in trials})},
        "trials": [
            {"success": t.success, "stop": t.stop, "steps": t.steps, "final_contour_rms_mm": 1e3 * t.final_rms_m}
            for t in trials
        ],
    }


@dataclass(frozen=True)
class CableWorld:
    """``world.kind = "cable"``: the ``[cable]`` object shaped by its gripper, seen through ``[shape_servo]``'s
    sensor and features; training samples come from babbling the gripper (recorded beside the model, or read from
    ``--dataset``), and the servo protocol is ``[shape_servo]``'s."""

    cfg: Mapping[str, Any]
    kind: ClassVar[str] = "cable"
    protocol_section: ClassVar[str] = "shape_servo"
    takes_dataset: ClassVar[bool] = True

    @property
    def settings(self) -> ShapeServo:
        return section(self.cfg, "shape_servo")

    @property
    def spec(self) -> CableSpec:
        return CableSpec.from_mapping(self.cfg["cable"])

    @contextmanager
    def opened(self) -> Iterator[tuple[CablePlant, Sensor]]:
        """The plant and its sensor, closed on leaving the block."""
        s = self.settings
        features = shape_features(s)
        plant = CablePlant(self.spec)
        try:
            kind = VisionSensor if s.sensor == "vision" else TruthSensor
            sensor = kind(plant, features, s.points)
            try:
                yield plant, sensor
            finally:
                sensor.close()
        finally:
            plant.close()

    def _babbling(self, dataset: str | Path | None, record_to: Path | None, log: Log) -> Babble:
        """A babbling run: read from ``dataset``, or recorded (and saved to ``record_to``)."""
        if dataset is not None:
            return load_babbling(dataset, self.cfg, shape_features(self.settings).dim)
        with self.opened() as (plant, sensor):
            n = self.settings.babble_samples
            log(f"babbling: {n} gripper moves on the {self.settings.sensor}-sensed cable ...")
            data = babble(plant, sensor, n, seed=self.cfg["training"]["seed"])
        if record_to is not None:
            save_babbling(record_to, data, self.cfg)
            log(f"babbling run written to {record_to} ({data.dropped} moves dropped: snaps or no settle)")
        return data

    def _train_on(self, data: Babble, progress: bool = False, on_checkpoint: Checkpoint | None = None) -> TrainingRun:
        """The network trained on a babbling run; its pose bundles span the gripper box."""
        box = self.spec.gripper_box
        record = {"kind": "cable gripper (x, z, pitch)", "n_joints": 3, "box": box.tolist()}
        samples = babbling_samples(data, self.settings.period_s)
        return train_samples(self.cfg, box, samples, progress, on_checkpoint, robot_record=record)

    def train(
        self,
        dataset: str | Path | None,
        record_to: Path,
        progress: bool,
        log: Log,
        on_checkpoint: Checkpoint | None = None,
    ) -> TrainingRun:
        return self._train_on(self._babbling(dataset, record_to, log), progress, on_checkpoint)

    def babble(self, out: str | Path | None, robot: str | None, camera: str | None, dry_run: bool, log: Log) -> None:
        if robot not in (None, "sim") or camera not in (None, "sim") or dry_run:
            raise DmsnnError("the cable world is simulated: --robot, --camera and --dry-run do not apply to it")
        if out is None:
            raise DmsnnError("dmsnn babble needs --out DATA.npz")
        self._babbling(None, Path(out), log)

    def controller(self, model: TrainedModel, name: str, plant: CablePlant, sensor: Sensor) -> Controller:
        """The one controller factory of this world (:data:`~dmsnn.config.SHAPE_CONTROLLERS`)."""
        if name in ("dmsnn", "dmsnn-adapting"):
            return dmsnn_controller(model, period_s=self.settings.period_s, adapting=name == "dmsnn-adapting")
        if name == "linear":
            return LinearMapController(model.linear_map)
        if name == "broyden":
            return BroydenController(plant_probe(plant, sensor), plant.lo, plant.hi)
        if name == "fd-jacobian":
            return FdJacobianController(lambda: fd_jacobian(plant, sensor))
        raise _unknown_controller(name)

    def tasks(self, plant: CablePlant, sensor: Sensor, n: int, seed: int) -> list[ShapeTask]:
        """``n`` shapes at random poses (seeded) and a start pose for each; with ``shape_servo.target_set = "far"``
        only the starts at least ``far_min_rms_mm`` (contour RMS) from their target."""
        s = self.settings
        return make_tasks(plant, sensor, n, seed, s.far_min_rms_mm / 1e3 if s.target_set == "far" else 0.0)

    def with_target_set(self, name: str) -> CableWorld:
        """This world with ``shape_servo.target_set = name`` (checked: "random" or "far")."""
        return replace(self, cfg=load_config(self.cfg, [f'shape_servo.target_set="{name}"']))

    def run(
        self,
        model: TrainedModel,
        names: list[str],
        targets: int,
        seed: int,
        progress: bool = False,
        on_trial: Callable[[str, ShapeTask, TrialResult], None] | None = None,
        observer: ServoObserver | None = None,
    ) -> dict[str, list[TrialResult]]:
        """Every controller of ``names`` over the same ``targets`` tasks (``seed``), each period shown to
        ``observer`` (None: no one)."""
        settings = servo_settings(self.settings)
        out: dict[str, list[TrialResult]] = {}
        with self.opened() as (plant, sensor):
            tasks = self.tasks(plant, sensor, targets, seed)
            for name in names:
                ctl = self.controller(model, name, plant, sensor)
                out[name] = []
                with progress_bar(show=progress, desc=name, unit="trial", total=len(tasks)) as bar:
                    for index, task in enumerate(tasks):
                        result = shape_servo_trial(
                            plant, sensor, ctl, task.target_points, settings, task.start, observer, index
                        )
                        out[name].append(result)
                        if on_trial is not None:
                            on_trial(name, task, result)
                        bar.update(1)
        return out

    def filmed_trial(self, model: TrainedModel, name: str, task: ShapeTask) -> tuple[TrialResult, list[np.ndarray]]:
        """One trial of controller ``name`` on ``task`` and the camera's frame (H, W, 3) uint8 of each of its
        readings (frame i: the shape of ``rms_m[i]``), rendered beside the sensor, whichever it is."""
        with self.opened() as (plant, sensor):
            camera = CableCamera(plant)
            try:
                filming = FilmingSensor(sensor, camera)
                ctl = self.controller(model, name, plant, sensor)
                settings = servo_settings(self.settings)
                result = shape_servo_trial(plant, filming, ctl, task.target_points, settings, start=task.start)
            finally:
                camera.close()
        return result, filming.frames

    def servo(self, model: TrainedModel, model_path: str | Path, request: ServoRequest, log: Log) -> dict[str, Any]:
        flags = {k: v for k, v in request.device_flags().items() if k != "--dataset"}
        if flags:
            raise DmsnnError(f"{', '.join(flags)}: the cable world is simulated; these flags do not apply to it")
        request.refuse_loop_flags(self.kind)
        if request.controller not in SHAPE_CONTROLLERS:  # before any work; the factory refuses it alike
            raise _unknown_controller(request.controller)
        world = self if request.target_set is None else self.with_target_set(request.target_set)
        trials = world.run(
            model, [request.controller], request.targets, request.seed, progress=True, observer=request.observer
        )
        target_set = world.settings.target_set
        summary = {**summarize(request.controller, trials[request.controller]), "target_set": target_set}
        log(
            f"{request.controller} shape servoing: success {summary['success_rate']:.0%} of {summary['n_targets']} "
            f"{target_set} targets, median final contour RMS {summary['final_contour_rms_mm']:.2f} mm, median steps "
            f"{summary['median_steps']:.0f}"
        )
        return summary

    def sweep_data(
        self, dataset: str | Path | None, loaded: dict[str, dict[str, np.ndarray]], where: str
    ) -> dict[str, np.ndarray] | None:
        if dataset is None:
            return None  # each run babbles its own (seconds)
        key = repr((self.cfg["cable"], {k: self.cfg["shape_servo"][k] for k in ("features", "harmonics", "points")}))
        if key not in loaded:
            data = load_babbling(dataset, self.cfg, shape_features(self.settings).dim)
            loaded[key] = {
                "pose": data.pose,
                "features": data.features,
                "dpose": data.dpose,
                "dfeatures": data.dfeatures,
            }
        return loaded[key]

    def sweep_run(self, data: Mapping[str, np.ndarray] | None) -> dict[str, Any]:
        if data is None:
            babbled = self._babbling(None, None, lambda line: None)
        else:
            babbled = Babble(data["pose"], data["features"], data["dpose"], data["dfeatures"], 0)
        model = self._train_on(babbled).model
        s = self.settings
        summary = summarize("dmsnn", self.run(model, ["dmsnn"], s.targets, s.seed)["dmsnn"])
        return {k: v for k, v in summary.items() if k not in ("trials", "stops")}
