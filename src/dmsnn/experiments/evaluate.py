"""Evaluate a trained model (or a baseline) with the configured servo protocol."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..config import CONTROLLERS
from ..control import (
    LinearMapController,
    PinvController,
    ServoReport,
    ServoSettings,
    run_protocol,
    servo_trial,
    trial_pairs,
)
from ..control.controllers import Controller
from ..control.online_learning import dmsnn_controller
from ..model.trained import TrainedModel
from ..training.trainer import train
from . import figures


def make_controller(model: TrainedModel, kind: str = "dmsnn") -> Controller:
    """The DMSNN itself (adapting if the model's ``control.online_learning.enabled``), or a baseline on the same
    robot/data: ``pinv`` or ``linear``."""
    if kind == "dmsnn":
        return dmsnn_controller(model)
    if kind == "pinv":
        return PinvController(model.robot)
    if kind == "linear":
        return LinearMapController(model.linear_map)
    raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {kind!r}")


def servo_report(
    model: TrainedModel, kind: str = "dmsnn", servo: Mapping[str, Any] | None = None, progress: bool = False
) -> ServoReport:
    """Run the servo protocol of ``model.config`` (``servo`` overrides its [servo] keys); ``progress``: a bar on
    stderr."""
    cfg = dict(model.config)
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
    )


def train_and_servo(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Train ``cfg`` and run its own servo protocol: the JSON of ``dmsnn servo`` (a top-level task for executors)."""
    model = train(cfg).model
    return {**servo_report(model).summary(), "layout": model.layout.name, "n_neurons": model.spec.n_neurons}


def servo_2d_figure(models: Sequence[tuple[str, TrainedModel]], out: Path) -> Path:
    """Fig. servo_2d: each labelled model driven to the first target of its servo seed (the first with arrows)."""
    (label, first), *rest = models
    cfg, robot = first.config, first.robot
    q0, xd = trial_pairs(robot, 1, cfg["servo"]["seed"])[0]
    settings = ServoSettings.from_config(cfg)
    trial = servo_trial(robot, make_controller(first), q0, xd, settings)
    others = [(name, servo_trial(robot, make_controller(m), q0, xd, settings).path) for name, m in rest]
    arm = robot.joint_positions(q0) if hasattr(robot, "joint_positions") else None
    return figures.plot_servo_2d(
        trial.path, trial.target_x, trial.v_desired, trial.v_achieved, out, arm_points=arm, label=label, others=others
    )
