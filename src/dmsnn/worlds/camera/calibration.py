"""The camera's rotation from the babbling data: what the analytic baseline needs, without a camera model.

The marker's camera-frame velocity is ẋ_cam = Rᵀ J(θ) θ̇, with J the arm's positional Jacobian in the
base frame (m/rad) and R the base→camera rotation (columns: the OpenCV camera axes in the base frame,
as ``MujocoCameraArm.camera_rotation_cv``). The camera's position drops out of velocities: p_cam =
Rᵀ (p_base − c) with c constant gives ṗ_cam = Rᵀ ṗ_base. The servo loop measures depth and
back-projects through the camera's own intrinsics, so R is all the analytic baseline needs.

Each pair of consecutive babbling frames gives b = Δ(marker position)/Δt from the camera and
a = J(θ_mid) θ̇ from the encoders over the same interval. R minimises Σ‖b − Rᵀ a‖² over rotations:
orthogonal Procrustes (SVD, det +1), refitted once without gross outliers. Planar babbling moves the
marker in a plane, so its velocities span two dimensions: the SVD fixes the third axis by det +1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ...errors import DmsnnError
from ...robots import Kinematics
from .dataset import consecutive_rows, require_observations

MIN_PAIRS = 10
MIN_SPEED_M_S = 0.005  # pairs slower than this (the marker nearly still) carry mostly tracking noise
OUTLIER_FACTOR = 5.0  # pairs with a residual above this times the median are dropped before the refit


@dataclass(frozen=True)
class CameraCalibration:
    """``rotation`` (3, 3): columns the camera axes in the base frame; the fit's rms residual and the rms
    camera speed over the ``n_pairs`` pairs it used (m/s)."""

    rotation: np.ndarray
    residual_rms_m_s: float
    speed_rms_m_s: float
    n_pairs: int

    @property
    def relative_residual(self) -> float:
        return self.residual_rms_m_s / self.speed_rms_m_s

    def summary(self) -> dict[str, object]:
        return {
            "rotation": self.rotation.tolist(),
            "residual_rms_m_s": self.residual_rms_m_s,
            "relative_residual": self.relative_residual,
            "n_pairs": self.n_pairs,
        }


def procrustes_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation Q (det +1) that minimises Σ‖b_i − Q a_i‖² over row pairs of ``a``, ``b`` (n, 3)."""
    u, _, vt = np.linalg.svd(np.asarray(b, float).T @ np.asarray(a, float))
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, 1.0, d]) @ vt


def rotation_angle_deg(r1: np.ndarray, r2: np.ndarray) -> float:
    """The angle (deg) of the rotation that takes ``r1`` to ``r2``."""
    c = (np.trace(np.asarray(r1, float).T @ np.asarray(r2, float)) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def velocity_pairs(data: Mapping[str, np.ndarray], robot: Kinematics, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(a, b), each (n, 3) m/s: base-frame velocity J θ̇ from the encoders and camera-frame velocity from
    consecutive frames (0.5 to 2 sample periods apart; a lost frame breaks the chain)."""
    require_observations(data, "estimating the camera rotation")
    theta, thetadot, t, p = data["theta"], data["thetadot"], data["time"], data["marker_m"]
    k = consecutive_rows(t, period_s)
    b = (p[k] - p[k - 1]) / (t[k] - t[k - 1])[:, None]
    a = np.array([robot.jacobian(theta[i] + 0.5 * period_s * thetadot[i]) @ thetadot[i] for i in k]).reshape(-1, 3)
    return a, b


def estimate_camera_rotation(data: Mapping[str, np.ndarray], robot: Kinematics, period_s: float) -> CameraCalibration:
    """The base→camera rotation fitted to a babbling dataset (``period_s``: its sample period, s)."""
    a, b = velocity_pairs(data, robot, period_s)
    moving = np.linalg.norm(b, axis=1) >= MIN_SPEED_M_S
    a, b = a[moving], b[moving]
    if len(a) < MIN_PAIRS:
        raise DmsnnError(
            f"only {len(a)} pairs of consecutive frames with the marker moving at least {MIN_SPEED_M_S} m/s: "
            f"the camera rotation needs {MIN_PAIRS} or more (babble longer)"
        )
    q = procrustes_rotation(a, b)
    res = np.linalg.norm(b - a @ q.T, axis=1)
    keep = res <= OUTLIER_FACTOR * np.median(res)
    if not keep.all() and keep.sum() >= MIN_PAIRS:
        a, b = a[keep], b[keep]
        q = procrustes_rotation(a, b)
        res = np.linalg.norm(b - a @ q.T, axis=1)
    return CameraCalibration(
        q.T, float(np.sqrt(np.mean(res**2))), float(np.sqrt(np.mean(np.sum(b**2, axis=1)))), len(a)
    )


def encoder_camera_velocity(
    data: Mapping[str, np.ndarray], robot: Kinematics, rotation: np.ndarray, dims: int
) -> np.ndarray:
    """(n, dims) m/s: each sample's encoder velocity seen through ``rotation``, (Rᵀ J(θ) θ̇)[:dims] (Fig. filter)."""
    rot = np.asarray(rotation, float)
    return np.array([(rot.T @ robot.jacobian(q) @ qd)[:dims] for q, qd in zip(data["theta"], data["thetadot"])])
