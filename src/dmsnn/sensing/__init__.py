"""Sensing: camera model and interfaces, arm views, colour-marker tracking, first-order filtering."""

from .arms import ArmSubset, DryRunArm
from .camera import Camera, CameraIntrinsics, CameraPose, Frame, RobotArm
from .tracker import FirstOrderFilter, MarkerLost, MarkerTracker, Observation

__all__ = [
    "ArmSubset",
    "Camera",
    "CameraIntrinsics",
    "CameraPose",
    "DryRunArm",
    "FirstOrderFilter",
    "Frame",
    "MarkerLost",
    "MarkerTracker",
    "Observation",
    "RobotArm",
]
