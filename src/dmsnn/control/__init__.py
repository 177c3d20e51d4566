"""Controllers, the servo loop and its metrics."""

from .controllers import Controller, DmsnnController, LinearMapController, PinvController
from .servo import ServoReport, ServoSettings, Trial, run_protocol, servo_trial, trial_pairs

__all__ = [
    "Controller",
    "DmsnnController",
    "LinearMapController",
    "PinvController",
    "ServoReport",
    "ServoSettings",
    "Trial",
    "run_protocol",
    "servo_trial",
    "trial_pairs",
]
