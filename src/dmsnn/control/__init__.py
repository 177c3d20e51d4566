"""Controllers, the servo loops and their metrics, the worlds they run in, and the one protocol runner."""

from ..config import CONTROLLERS
from .camera_world import CameraWorld, ServoTask
from .controllers import Controller, DmsnnController, LinearMapController, PinvController
from .joint_limits import clip_to_ranges
from .kinematic_world import KinematicWorld, run_protocol
from .online_learning import AdaptiveDmsnnController, Learner, OnlineLearningSettings, dmsnn_controller
from .protocol import World, run_targets
from .servo import ServoReport, ServoSettings, Trial, servo_trial, trial_pairs

__all__ = [
    "CONTROLLERS",
    "AdaptiveDmsnnController",
    "CameraWorld",
    "Controller",
    "DmsnnController",
    "KinematicWorld",
    "Learner",
    "LinearMapController",
    "OnlineLearningSettings",
    "PinvController",
    "ServoReport",
    "ServoSettings",
    "ServoTask",
    "Trial",
    "World",
    "clip_to_ranges",
    "run_protocol",
    "run_targets",
    "servo_trial",
    "dmsnn_controller",
    "trial_pairs",
]
