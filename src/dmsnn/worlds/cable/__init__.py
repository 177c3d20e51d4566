"""A deformable-object world: a planar cable shaped by a gripper, seen by a camera, servoed by its shape's
features (the future work of Navarro-Alarcon & Liu, "Fourier-based shape servoing", IEEE T-RO 2018)."""

from .camera import CableCamera, OrthoGeometry
from .contour import ContourError, cable_mask, extract_centerline
from .features import FourierFeatures, PointFeatures
from .geometry import arc_length, contour_rms_m, resample_by_arc_length
from .plant import CablePlant, MoveReport, PlantState
from .sensor import Reading, Sensor, TruthSensor, VisionSensor
from .spec import SHIPPED, SOFT, VARIANTS, CableSpec

__all__ = [
    "SHIPPED",
    "SOFT",
    "VARIANTS",
    "CableCamera",
    "CablePlant",
    "CableSpec",
    "ContourError",
    "FourierFeatures",
    "MoveReport",
    "OrthoGeometry",
    "PlantState",
    "PointFeatures",
    "Reading",
    "Sensor",
    "TruthSensor",
    "VisionSensor",
    "arc_length",
    "cable_mask",
    "contour_rms_m",
    "extract_centerline",
    "resample_by_arc_length",
]
