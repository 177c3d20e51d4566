"""A deformable-object world: a planar cable shaped by a gripper, seen by a camera, servoed by its shape's
features (the future work of Navarro-Alarcon & Liu, "Fourier-based shape servoing", IEEE T-RO 2018)."""

from .baselines import BroydenController, FdJacobianController, LinearMapController, fd_jacobian, plant_probe
from .camera import CableCamera, OrthoGeometry
from .contour import ContourError, cable_mask, extract_centerline
from .features import FourierFeatures, PointFeatures
from .geometry import arc_length, contour_rms_m, resample_by_arc_length
from .plant import CablePlant, MoveReport, PlantState
from .sensor import Reading, Sensor, TruthSensor, VisionSensor
from .shape_servo import (
    Babble,
    ServoSettings,
    ShapeTask,
    TrialResult,
    babble,
    clip_step,
    make_tasks,
    random_poses,
    shape_servo_trial,
)
from .spec import SHIPPED, SOFT, VARIANTS, CableSpec

__all__ = [
    "SHIPPED",
    "SOFT",
    "VARIANTS",
    "Babble",
    "BroydenController",
    "CableCamera",
    "CablePlant",
    "CableSpec",
    "ContourError",
    "FdJacobianController",
    "FourierFeatures",
    "LinearMapController",
    "MoveReport",
    "OrthoGeometry",
    "PlantState",
    "PointFeatures",
    "Reading",
    "Sensor",
    "ServoSettings",
    "ShapeTask",
    "TrialResult",
    "TruthSensor",
    "VisionSensor",
    "arc_length",
    "babble",
    "cable_mask",
    "clip_step",
    "contour_rms_m",
    "extract_centerline",
    "fd_jacobian",
    "make_tasks",
    "plant_probe",
    "random_poses",
    "resample_by_arc_length",
    "shape_servo_trial",
]
