"""The kinematic world: a :class:`Kinematics` model servoed in closed loop (:func:`~dmsnn.control.servo.servo_trial`)
on its own forward kinematics and Jacobian, the paper's protocol in it (:func:`run_protocol`, :func:`servo_report`),
and the world the commands see (:class:`KinematicWorld`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..config import CONTROLLERS
from ..control.controllers import Controller, LinearMapController, PinvController
from ..control.observer import ServoObserver
from ..control.online_learning import dmsnn_controller
from ..control.protocol import run_targets
from ..control.servo import ServoReport, ServoSettings, Trial, servo_trial, trial_pairs
from ..errors import ConfigError, DmsnnError
from ..robots import Kinematics
from ..sensing.latency import DelayLine, Latency
from ..settings_tree import load_settings
from ..trained import TrainedModel
from ..training.trainer import TrainingRun, train
from .base import Checkpoint, Log, ServoRequest

MAX_TRIAL_BYTES = 4 * 2**30
NO_LATENCY = Latency()


@dataclass(frozen=True)
class KinematicTrials:
    """``robot`` servoed with ``settings``; a task is a (start joints (rad), target position (m)) pair, as
    :func:`~.servo.trial_pairs` draws them; ``observer`` is shown every period (None: no one). ``sensor``: the
    position the controller senses arrives through this delay line (None: at once)."""

    robot: Kinematics
    settings: ServoSettings
    observer: ServoObserver | None = None
    sensor: DelayLine | None = None

    def trial(self, name: str, controller: Controller, task: tuple[np.ndarray, np.ndarray], index: int) -> Trial:
        q_start, x_target = task
        return servo_trial(
            self.robot,
            controller,
            q_start,
            x_target,
            self.settings,
            target_index=index,
            observer=self.observer,
            sensor=self.sensor,
        )


def run_protocol(
    robot: Kinematics,
    controller: Controller,
    settings: ServoSettings,
    n_targets: int,
    repeats: int,
    seed: int,
    progress: bool = False,
    observer: ServoObserver | None = None,
    latency: Latency = NO_LATENCY,
) -> ServoReport:
    """The paper's protocol: ``repeats`` servo runs to each of ``n_targets`` seeded random targets (each period
    shown to ``observer``, if any); ``latency``: of the sensed position, at one sample per loop period.

    Refused (ConfigError) before it starts when the trials could hold more than
    :data:`MAX_TRIAL_BYTES` (each keeps its path and velocities, up to ``max_steps`` rows).
    """
    need = n_targets * repeats * (settings.max_steps + 1) * 3 * robot.task_dim * 8
    if need > MAX_TRIAL_BYTES:
        raise ConfigError(
            f"servo.targets x servo.repeats (--targets x --repeats) = {n_targets} x {repeats} trials of up to "
            f"{settings.max_steps} steps could need {need / 2**30:.1f} GiB (limit {MAX_TRIAL_BYTES / 2**30:.0f} GiB)"
        )
    tasks = trial_pairs(robot, n_targets, seed)
    world = KinematicTrials(robot, settings, observer, latency.line(settings.period_s))
    trials = run_targets(world, {controller.name: controller}, tasks, repeats, progress)
    return ServoReport(controller.name, trials[controller.name], settings.rate.rate_hz)


def make_controller(model: TrainedModel, kind: str = "dmsnn") -> Controller:
    """The DMSNN itself (adapting if the model's ``control.online_learning.enabled``), or a baseline on the same
    robot/data: ``pinv`` or ``linear``."""
    if kind == "dmsnn":
        return dmsnn_controller(model)
    if kind == "pinv":
        return PinvController(model.robot)
    if kind == "linear":
        return LinearMapController(model.linear_map)
    raise ConfigError(f"--controller for an arm's model must be one of {list(CONTROLLERS)}, got {kind!r}")


def servo_report(
    model: TrainedModel,
    kind: str = "dmsnn",
    servo: Mapping[str, Any] | None = None,
    progress: bool = False,
    observer: ServoObserver | None = None,
) -> ServoReport:
    """Run the servo protocol of the model's settings (``servo`` overrides its [servo] keys); ``progress``: a bar on
    stderr; ``observer``: shown every period."""
    cfg = model.settings.to_dict()
    if servo:
        cfg["servo"] = {**cfg["servo"], **servo}
    s = cfg["servo"]
    return run_protocol(
        model.robot,
        make_controller(model, kind),
        ServoSettings.from_config(cfg),
        s["targets"],
        s["repeats"],
        s["seed"],
        progress,
        observer,
        Latency.from_config(cfg),
    )


def train_and_servo(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Train ``cfg`` and run its own servo protocol: the JSON of ``dmsnn servo`` (a top-level task for executors)."""
    model = train(load_settings(cfg)).model
    return {**servo_report(model).summary(), "layout": model.layout.name, "n_neurons": model.spec.n_neurons}


def servo_table(rows: list[dict[str, Any]]) -> str:
    """The servo protocol's summaries as the table ``dmsnn servo`` and ``dmsnn demo`` print, one row each."""
    lines = [f"{'controller':<18} {'success':>8} {'e_mean mm':>10} {'sigma mm':>9} {'dir err deg':>12} {'xi':>7}"]
    for s in rows:
        lines.append(
            f"{s['controller']:<18} {s['success_rate']:>8.0%} {s['e_mean_mm']:>10.2f} {s['sigma_servoing_mm']:>9.2f}"
            f" {s['direction_error_deg']:>12.1f} {s['xi']:>7.3f}"
        )
    return "\n".join(lines)


@dataclass(frozen=True)
class KinematicWorld:
    """``world.kind = "kinematic"``: samples drawn from the robot's own model, the paper's servo protocol
    (``[servo]``) on it; no devices, no recorded babbling."""

    cfg: Mapping[str, Any]
    kind: ClassVar[str] = "kinematic"
    protocol_section: ClassVar[str] = "servo"
    takes_dataset: ClassVar[bool] = False

    def train(
        self,
        dataset: str | Path | None,
        record_to: Path,
        progress: bool,
        log: Log,
        on_checkpoint: Checkpoint | None = None,
    ) -> TrainingRun:
        if dataset is not None:
            raise DmsnnError("--dataset (a recorded camera babbling run) applies to camera-world configs only")
        return train(load_settings(self.cfg), progress=progress, on_checkpoint=on_checkpoint)

    def babble(self, out: str | Path | None, robot: str | None, camera: str | None, dry_run: bool, log: Log) -> None:
        raise DmsnnError(
            'dmsnn babble needs a UR3 config of the camera world (ur3-planar, ur3-spatial: world.kind = "camera"); '
            f"got world.kind {self.kind!r}"
        )

    def servo(self, model: TrainedModel, model_path: str | Path, request: ServoRequest, log: Log) -> dict[str, Any]:
        model.robot  # noqa: B018 -- a model trained on a custom robot is refused here, before any work
        request.refuse_cable_flags(self.kind)
        if request.device_flags():
            raise DmsnnError(
                f"{', '.join(request.device_flags())}: --robot, --camera, --target-px, --dataset and --dry-run apply "
                "to camera-world models only"
            )
        servo = {"targets": request.targets, "repeats": request.repeats, "seed": request.seed, **request.loop}
        summary = servo_report(model, request.controller, servo, progress=True, observer=request.observer).summary()
        log(servo_table([summary]))
        return summary

    def sweep_data(
        self, dataset: str | Path | None, loaded: dict[str, dict[str, np.ndarray]], where: str
    ) -> dict[str, np.ndarray] | None:
        if dataset is not None:
            raise ConfigError("--dataset (a recorded UR3 babbling run) applies to camera-world configs only")
        return None

    def sweep_run(self, data: Mapping[str, np.ndarray] | None) -> dict[str, Any]:
        return train_and_servo(self.cfg)
