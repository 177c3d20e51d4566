"""Colour-marker tracking as in paper §IV-A, with OpenCV.

Gaussian blur → HSV → inRange mask → morphological open and close → largest contour →
image moments (rho_x = M10/M00, rho_y = M01/M00) → depth at the centroid (median over the
marker's pixels next to the centroid, corrected from the front surface the camera sees to
the sphere's centre along the viewing ray) → back-projection (paper eq. 20). A frame without a
large enough blob, or with no depth in the camera's range under it, raises :class:`MarkerLost`; a frame
that cannot be one (wrong shape or dtype, colour and depth of different sizes, not the camera's size, a time
that is not finite) raises :class:`~dmsnn.errors.SensorError` naming what was wrong; nothing is silently replaced.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ..errors import SensorError
from .camera import Frame


class MarkerLost(SensorError):
    """The marker is not visible in the frame (or has no valid depth)."""


@dataclass(frozen=True)
class Observation:
    """Marker centroid (px), its depth and camera-frame position of its centre (m), blob area (px)."""

    u: float
    v: float
    depth_m: float
    position_m: np.ndarray
    area_px: float


@dataclass(frozen=True)
class MarkerTracker:
    """HSV colour segmentation of a spherical marker of ``radius_m``.

    ``hsv_lo``/``hsv_hi``: OpenCV HSV bounds (H in 0..179); ``blur_ksize`` and
    ``morph_ksize`` odd kernel sizes (px); ``min_area_px`` below which the marker counts
    as lost; ``depth_window_px`` half-size of the depth sampling window; ``max_depth_m`` the farthest depth
    the camera measures (a D415's 10 m), beyond which depth counts as no return.
    """

    hsv_lo: tuple[int, int, int] = (40, 80, 40)
    hsv_hi: tuple[int, int, int] = (85, 255, 255)
    blur_ksize: int = 5
    morph_ksize: int = 3
    min_area_px: float = 20.0
    radius_m: float = 0.02
    depth_window_px: int = 1
    max_depth_m: float = 10.0

    @classmethod
    def from_config(cls, section: Mapping[str, Any]) -> MarkerTracker:
        return cls(
            tuple(section["hsv_lo"]),
            tuple(section["hsv_hi"]),
            section["blur_ksize"],
            section["morph_ksize"],
            section["min_area_px"],
            section["marker_radius_m"],
            section["depth_window_px"],
        )

    def mask(self, rgb: np.ndarray) -> np.ndarray:
        """Binary marker mask (uint8 0/255) of an RGB image."""
        blurred = cv2.GaussianBlur(rgb, (self.blur_ksize, self.blur_ksize), 0)
        hsv = cv2.cvtColor(blurred, cv2.COLOR_RGB2HSV)
        m = cv2.inRange(hsv, np.array(self.hsv_lo, np.uint8), np.array(self.hsv_hi, np.uint8))
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (self.morph_ksize, self.morph_ksize))
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, kernel)
        return cv2.morphologyEx(m, cv2.MORPH_CLOSE, kernel)

    def detect(self, frame: Frame) -> Observation:
        """Locate the marker; MarkerLost if no blob of at least ``min_area_px`` or no valid depth under it."""
        check_frame(frame)
        m = self.mask(frame.rgb)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not contours:
            raise MarkerLost("marker not found in the frame (no pixel in the colour range)")
        best = max(contours, key=cv2.contourArea)
        blob = np.zeros_like(m)
        cv2.drawContours(blob, [best], -1, 255, thickness=cv2.FILLED)
        mom = cv2.moments(blob, binaryImage=True)
        if mom["m00"] < self.min_area_px:
            raise MarkerLost(f"marker blob of {mom['m00']:.0f} px is below min_area_px = {self.min_area_px:g}")
        u, v = mom["m10"] / mom["m00"], mom["m01"] / mom["m00"]
        r = self.depth_window_px
        iu, iv = int(round(u)), int(round(v))
        win = (slice(max(iv - r, 0), iv + r + 1), slice(max(iu - r, 0), iu + r + 1))
        dw = frame.depth[win]
        d = dw[(blob[win] > 0) & np.isfinite(dw) & (dw > 0)]
        if d.size == 0:
            raise MarkerLost(f"no valid depth under the marker at ({u:.1f}, {v:.1f}) px")
        if np.all(d > self.max_depth_m):  # a saturated sensor or a wrong depth scale (65535 z16 units = 65.5 m)
            raise MarkerLost(
                f"depth under the marker at ({u:.1f}, {v:.1f}) px is {float(np.median(d)):.3g} m, beyond the camera's "
                f"range (0, {self.max_depth_m:g}] m: no valid depth (a saturated sensor or a wrong depth scale)"
            )
        d = d[d <= self.max_depth_m]
        # the ray through the centroid meets the sphere r / |p| before its centre: z_c = z_seen + r cos(ray angle)
        k = frame.intrinsics
        cos_ray = 1.0 / np.sqrt(1.0 + ((u - k.cx) / k.fx) ** 2 + ((v - k.cy) / k.fy) ** 2)
        z = float(np.median(d)) + self.radius_m * cos_ray
        return Observation(u, v, z, frame.intrinsics.back_project(u, v, z), float(mom["m00"]))


def check_frame(frame: Frame) -> None:
    """SensorError naming what is wrong unless ``frame`` is one its camera can take: rgb (H, W, 3) uint8, depth
    (H, W) float (m), both of the intrinsics' width W x height H, and a finite time."""
    k = frame.intrinsics
    size = f"{k.width} x {k.height} px (the camera's intrinsics)"
    rgb, depth = frame.rgb, frame.depth
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.shape != (k.height, k.width, 3):
        raise SensorError(
            f"colour frame of shape {getattr(rgb, 'shape', None)} and dtype {getattr(rgb, 'dtype', type(rgb).__name__)}"
            f"; expected ({k.height}, {k.width}, 3) uint8 RGB, {size}"
        )
    if not isinstance(depth, np.ndarray) or depth.dtype.kind != "f" or depth.shape != (k.height, k.width):
        raise SensorError(
            f"depth frame of shape {getattr(depth, 'shape', None)} and dtype "
            f"{getattr(depth, 'dtype', type(depth).__name__)}; expected ({k.height}, {k.width}) float metres, "
            f"the colour frame's size, {size}"
        )
    if not isinstance(frame.time_s, int | float | np.floating) or not np.isfinite(frame.time_s):
        raise SensorError(f"frame time {frame.time_s!r} is not a finite time (s)")


@dataclass
class FirstOrderFilter:
    """The paper's s_f(t+1) = s_f(t) - lambda (s_f(t) - s(t+1)), 0 < lambda <= 1 (1 = no filtering)."""

    lam: float
    state: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not 0 < self.lam <= 1:
            raise ValueError(f"vision.filter_lambda must be in (0, 1], got {self.lam}")

    def reset(self, value: Sequence[float] | np.ndarray | None = None) -> None:
        self.state = None if value is None else np.asarray(value, float).copy()

    def __call__(self, sample: np.ndarray) -> np.ndarray:
        s = np.asarray(sample, float)
        self.state = s.copy() if self.state is None else self.state - self.lam * (self.state - s)
        return self.state.copy()
