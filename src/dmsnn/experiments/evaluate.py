"""Evaluate a trained model (or a baseline) with the configured servo protocol."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..control import DmsnnController, LinearMapController, PinvController, ServoReport, ServoSettings, run_protocol
from ..control.controllers import Controller
from ..training.trainer import TrainedModel

CONTROLLERS = ("dmsnn", "pinv", "linear")


def make_controller(model: TrainedModel, kind: str = "dmsnn") -> Controller:
    """The DMSNN itself, or a baseline on the same robot/data: ``pinv`` or ``linear``."""
    if kind == "dmsnn":
        return DmsnnController(model)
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
