"""The cable's camera: an orthographic MuJoCo camera looking along +y at the x-z plane.

Orthographic, not a far perspective camera: the cable moves only in the plane, and with parallel projection one
known scale (``pixels_per_m``) maps every pixel to metres exactly, without a depth to know or a distortion to
correct. Image column u grows with x, row v falls with z; pixel (u, v) (indices) covers the square whose centre is
x = cx + (u + 0.5 - W/2) / ppm, z = cz - (v + 0.5 - H/2) / ppm.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

from .plant import CAMERA, CablePlant  # noqa: E402
from .spec import CableSpec  # noqa: E402


@dataclass(frozen=True)
class OrthoGeometry:
    """Pixel <-> metre map of an orthographic view: ``width`` x ``height`` px, ``pixels_per_m``, centred on
    ``center_m`` (x, z)."""

    width: int
    height: int
    pixels_per_m: float
    center_m: tuple[float, float]

    @classmethod
    def of(cls, spec: CableSpec) -> OrthoGeometry:
        return cls(spec.image_width_px, spec.image_height_px, spec.pixels_per_m, spec.camera_center_m)

    def to_m(self, uv: np.ndarray) -> np.ndarray:
        """Pixel index coordinates (..., 2) as (u column, v row) to (x, z) in m."""
        uv = np.asarray(uv, dtype=float)
        x = self.center_m[0] + (uv[..., 0] + 0.5 - self.width / 2) / self.pixels_per_m
        z = self.center_m[1] - (uv[..., 1] + 0.5 - self.height / 2) / self.pixels_per_m
        return np.stack([x, z], axis=-1)

    def to_px(self, xz: np.ndarray) -> np.ndarray:
        """(x, z) in m (..., 2) to pixel index coordinates (u column, v row)."""
        xz = np.asarray(xz, dtype=float)
        u = (xz[..., 0] - self.center_m[0]) * self.pixels_per_m + self.width / 2 - 0.5
        v = -(xz[..., 1] - self.center_m[1]) * self.pixels_per_m + self.height / 2 - 0.5
        return np.stack([u, v], axis=-1)


class CableCamera:
    """Renders ``plant``'s scene from its orthographic camera into an RGB image (H, W, 3) uint8."""

    def __init__(self, plant: CablePlant) -> None:
        self.plant = plant
        self.geometry = OrthoGeometry.of(plant.spec)
        self._renderer = mujoco.Renderer(plant.model, self.geometry.height, self.geometry.width)

    def render(self) -> np.ndarray:
        """The current frame, RGB, rows top (high z) to bottom."""
        self._renderer.update_scene(self.plant.data, CAMERA)
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()
