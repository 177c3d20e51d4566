"""Controllers, the servo loops and their metrics, and the one protocol runner (the worlds they run in are
:mod:`dmsnn.worlds`)."""

from ..config import CONTROLLERS
from .controllers import Controller, DmsnnController, LinearMapController, PinvController
from .joint_limits import clip_to_ranges
from .online_learning import AdaptiveDmsnnController, Learner, OnlineLearningSettings, dmsnn_controller
from .protocol import Trials, run_targets
from .servo import ServoReport, ServoSettings, Trial, servo_trial, trial_pairs

__all__ = [
    "CONTROLLERS",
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
    "Trials",
    "clip_to_ranges",
    "run_targets",
    "servo_trial",
    "dmsnn_controller",
    "trial_pairs",
]
