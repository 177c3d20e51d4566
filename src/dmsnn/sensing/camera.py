"""Camera model and the sensor interfaces the servo loop talks to (real or simulated alike)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (OpenCV convention: x right, y down, z forward; pixel centres at integers)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def configured(cls, camera: Mapping[str, Any]) -> CameraIntrinsics:
        """The intrinsics a ``[camera]`` table describes: ``width`` x ``height`` px, square pixels of focal length
        ``focal_px``, the principal point at the image centre (the rendered camera's; a real camera reports its
        own after it opens)."""
        w, h, f = int(camera["width"]), int(camera["height"]), float(camera["focal_px"])
        return cls(w, h, f, f, (w - 1) / 2.0, (h - 1) / 2.0)

    def project(self, p_cam: np.ndarray) -> np.ndarray:
        """Pixel (u, v) of camera-frame points (..., 3) in metres."""
        p = np.asarray(p_cam, dtype=float)
        return np.stack([self.fx * p[..., 0] / p[..., 2] + self.cx, self.fy * p[..., 1] / p[..., 2] + self.cy], axis=-1)

    def back_project(self, u: float, v: float, depth_m: float) -> np.ndarray:
        """The paper's eq. 20: x1 = (u - c_x) x3 / F, x2 = (v - c_y) x3 / F, x3 = depth."""
        return np.array([(u - self.cx) * depth_m / self.fx, (v - self.cy) * depth_m / self.fy, depth_m])


@dataclass(frozen=True)
class CameraPose:
    """Where a camera stands: at ``pos_m``, looking at ``look_at_m`` (world frame, m), turned by ``roll_deg``
    (degrees) about its optical axis."""

    pos_m: np.ndarray
    look_at_m: np.ndarray
    roll_deg: float = 0.0

    @classmethod
    def configured(cls, camera: Mapping[str, Any]) -> CameraPose:
        """The pose of a ``[camera]`` config section."""
        return cls(
            np.asarray(camera["pos_m"], float),
            np.asarray(camera["look_at_m"], float),
            float(camera.get("roll_deg", 0.0)),
        )


@dataclass(frozen=True)
class Frame:
    """One RGB-D capture: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 metres along the optical axis (0 =
    no return)."""

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: CameraIntrinsics
    time_s: float


@runtime_checkable
class Camera(Protocol):
    """An RGB-D camera (a D415, or MuJoCo's rendering of one)."""

    intrinsics: CameraIntrinsics

    def capture(self) -> Frame:
        """The latest aligned colour + depth frame."""


@runtime_checkable
class RobotArm(Protocol):
    """A joint-velocity-controlled arm (a UR3 driver, or the MuJoCo model)."""

    n_joints: int

    def read_joints(self) -> np.ndarray:
        """Joint angles (rad) from the encoders."""

    def send_velocity(self, qdot: np.ndarray) -> None:
        """Command joint velocities (rad/s) until the next command."""

    def wait(self, duration_s: float) -> None:
        """Let ``duration_s`` of (real or simulated) time pass."""

    def stop(self) -> None:
        """Zero all joint velocities."""
