"""Curves in the x-z plane: arc-length resampling and the contour distance that judges shape servoing."""

from __future__ import annotations

import numpy as np

from ...errors import ConfigError, SensorError


def check_curve(name: str, points: np.ndarray, min_points: int = 2) -> np.ndarray:
    """``points`` as a float (K, 2) array of at least ``min_points`` finite points; SensorError otherwise."""
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < min_points:
        raise SensorError(f"{name} must be (K, 2) points (x, z) with K >= {min_points}; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise SensorError(f"{name} contains NaN or inf")
    return arr


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each point of a polyline (K,), starting at 0 (units of ``points``)."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def resample_by_arc_length(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points equally spaced in arc length along the polyline ``points`` (K, 2), first and last kept."""
    if n < 2:
        raise ConfigError(f"n_points must be at least 2; got {n}")
    pts = check_curve("curve", points)
    s = arc_length(pts)
    if s[-1] <= 0:
        raise SensorError("curve has zero length: all its points coincide")
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])])


def contour_rms_m(a: np.ndarray, b: np.ndarray, length_tol_m: float = 0.01) -> float:
    """RMS distance (m) between two contours of the same point count, point i of one to point i of the other
    (both equally spaced in arc length from the clamp, so points are matched by arc length).

    ConfigError if the point counts differ or the lengths differ by more than ``length_tol_m``: a target from
    another object (or a broken extraction) is not a shape to servo to."""
    pa, pb = check_curve("contour", a), check_curve("target contour", b)
    if pa.shape != pb.shape:
        raise ConfigError(f"target contour has {pb.shape[0]} points; the contour has {pa.shape[0]}: they must match")
    la, lb = arc_length(pa)[-1], arc_length(pb)[-1]
    if abs(la - lb) > length_tol_m:
        raise ConfigError(
            f"target contour is {lb * 1e3:.1f} mm long, the contour {la * 1e3:.1f} mm: they must agree within "
            f"length_tol_m = {length_tol_m * 1e3:.1f} mm"
        )
    return float(np.sqrt(np.mean(np.sum((pa - pb) ** 2, axis=1))))
