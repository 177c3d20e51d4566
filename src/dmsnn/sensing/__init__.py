"""Sensing: camera model and interfaces, colour-marker tracking, first-order filtering."""

from .camera import Camera, CameraIntrinsics, Frame, RobotArm
from .tracker import FirstOrderFilter, MarkerLost, MarkerTracker, Observation

__all__ = [
    "Camera",
    "CameraIntrinsics",
    "FirstOrderFilter",
    "Frame",
    "MarkerLost",
    "MarkerTracker",
    "Observation",
    "RobotArm",
]
