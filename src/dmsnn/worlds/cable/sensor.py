"""What the servo loop sees: the camera's image made into a centre line and its features."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .camera import CableCamera
from .contour import extract_centerline
from .geometry import resample_by_arc_length
from .plant import CablePlant


class ShapeFeatures(Protocol):
    """Features of a contour (n, 2) equally spaced in arc length: ``dim`` numbers called ``names``, in ``unit``."""

    dim: int
    names: tuple[str, ...]
    unit: str

    def __call__(self, points: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Reading:
    """One sensing: the centre line ``points_m`` (n, 2), m, clamp to tip, and its ``features`` (dim,)."""

    points_m: np.ndarray
    features: np.ndarray


class Sensor(Protocol):
    """Anything that reads the cable's shape now (SensorError when it cannot)."""

    features: ShapeFeatures

    def read(self) -> Reading: ...


class VisionSensor:
    """Render, segment, extract the centre line at ``n_points`` and compute ``features``: ContourError
    (a :class:`~dmsnn.errors.SensorError`) when the cable cannot be seen whole."""

    def __init__(self, plant: CablePlant, features: ShapeFeatures, n_points: int = 41) -> None:
        self.plant, self.features, self.n_points = plant, features, n_points
        self.camera = CableCamera(plant)

    def read(self) -> Reading:
        spec = self.plant.spec
        image = self.camera.render()
        clamp, ahead = spec.camera_turn(np.array([[0.0, 0.0], [1.0, 0.0]]))  # where the clamp and +x show
        geometry = self.camera.geometry
        points = extract_centerline(
            image, geometry, spec.radius_m, spec.length_m, self.n_points, tuple(clamp), tuple(ahead - clamp)
        )
        return Reading(points, self.features(points))

    def close(self) -> None:
        self.camera.close()


class TruthSensor:
    """The plant's ground-truth centre line, resampled and turned as the camera sees it (``camera_roll_deg``), and
    its features: no camera (tests, and a check of what vision costs)."""

    def __init__(self, plant: CablePlant, features: ShapeFeatures, n_points: int = 41) -> None:
        self.plant, self.features, self.n_points = plant, features, n_points

    def read(self) -> Reading:
        points = self.plant.spec.camera_turn(resample_by_arc_length(self.plant.centerline_m(), self.n_points))
        return Reading(points, self.features(points))

    def close(self) -> None:
        pass
