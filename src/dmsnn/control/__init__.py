"""Controllers, the servo loop and its metrics."""

from .controllers import Controller, DmsnnController, LinearMapController, PinvController
from .online_learning import AdaptiveDmsnnController, Learner, OnlineLearningSettings, dmsnn_controller
from .servo import ServoReport, ServoSettings, Trial, run_protocol, servo_trial, trial_pairs

__all__ = [
    "AdaptiveDmsnnController",
    "Controller",
    "DmsnnController",
    "Learner",
    "LinearMapController",
    "OnlineLearningSettings",
    "PinvController",
    "ServoReport",
    "ServoSettings",
    "Trial",
    "run_protocol",
    "servo_trial",
    "dmsnn_controller",
    "trial_pairs",
]
