"""The camera's view of a trial: a sensor that keeps the rendered frame of every reading, and those frames made
small and annotated with the target contour and the contour RMS (``dmsnn reproduce shape``'s camera.gif).

The cable is stateful, so a trial's frames are recorded while it runs (the loop reads through
:class:`FilmingSensor`), not re-rendered from its poses afterwards.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from .camera import CableCamera, OrthoGeometry
from .sensor import Reading, Sensor

TARGET_RGB = (255, 220, 0)  # the target contour, over the black background and the red cable
TEXT_RGB = (255, 255, 255)


class FilmingSensor:
    """A :class:`~dmsnn.worlds.cable.sensor.Sensor` that reads through ``sensor`` and keeps ``camera``'s frame
    (H, W, 3) uint8 of every reading that succeeds, in ``frames``: frame i is the shape of a trial's ``rms_m[i]``."""

    def __init__(self, sensor: Sensor, camera: CableCamera) -> None:
        self.sensor, self.camera = sensor, camera
        self.features = sensor.features
        self.frames: list[np.ndarray] = []

    def read(self) -> Reading:
        reading = self.sensor.read()
        self.frames.append(self.camera.render())
        return reading


def pick_frames(n: int, most: int) -> list[int]:
    """At most ``most`` (≥ 2) of ``n`` frame indices, evenly spaced, the first and the last included."""
    return sorted({int(i) for i in np.linspace(0, n - 1, min(n, most)).round()})


def annotated(
    frame: np.ndarray, geometry: OrthoGeometry, target_points: np.ndarray, text: str, scale: float
) -> np.ndarray:
    """``frame`` (H, W, 3) uint8 resized by ``scale``, the target contour (n, 2), m, drawn over it and ``text`` in
    its top-left corner."""
    out = cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    px = np.round(scale * (geometry.to_px(target_points) + 0.5) - 0.5).astype(np.int32)
    cv2.polylines(out, [px.reshape(-1, 1, 2)], isClosed=False, color=TARGET_RGB, thickness=1, lineType=cv2.LINE_AA)
    cv2.putText(out, text, (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, TEXT_RGB, 1, cv2.LINE_AA)
    return out


def trial_frames(
    frames: Sequence[np.ndarray],
    rms_m: Sequence[float],
    geometry: OrthoGeometry,
    target_points: np.ndarray,
    most: int = 60,
    scale: float = 0.5,
) -> list[np.ndarray]:
    """A trial's frames (one per reading, as :class:`FilmingSensor` keeps them) for a GIF: at most ``most``, evenly
    spaced, resized by ``scale``, each with the target contour and its step and contour RMS (``rms_m``, m)."""
    return [
        annotated(frames[i], geometry, target_points, f"step {i}  RMS {1e3 * rms_m[i]:.1f} mm", scale)
        for i in pick_frames(len(frames), most)
    ]
