"""Controllers, the servo loop and its metrics."""

from .controllers import Controller, DmsnnController, LinearMapController, PinvController
from .joint_limits import clip_to_ranges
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
    "clip_to_ranges",
    "run_protocol",
    "servo_trial",
    "dmsnn_controller",
    "trial_pairs",
]
