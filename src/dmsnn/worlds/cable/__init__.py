"""A deformable-object world: a planar cable shaped by a gripper, seen by a camera, servoed by its shape's
features (the future work of Navarro-Alarcon & Liu, "Fourier-based shape servoing", IEEE T-RO 2018)."""

from .features import FourierFeatures, PointFeatures
from .geometry import arc_length, contour_rms_m, resample_by_arc_length
from .plant import CablePlant, MoveReport, PlantState
from .spec import SHIPPED, SOFT, VARIANTS, CableSpec

__all__ = [
    "SHIPPED",
    "SOFT",
    "VARIANTS",
    "CablePlant",
    "CableSpec",
    "FourierFeatures",
    "MoveReport",
    "PlantState",
    "PointFeatures",
    "arc_length",
    "contour_rms_m",
    "resample_by_arc_length",
]
