"""Servo and differential-map accuracy metrics (paper Alg. 2, sigma_servoing, xi)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "algorithm2_max_deviation",
    "direction_error_deg",
    "e_mean_sigma",
    "segment_max_deviation",
    "straight_reference",
    "xi",
]

# Upper bound on path-by-reference distance entries held at once (~32 MB of float64).
_CHUNK_ELEMENTS = 1 << 22


def _as_points(name: str, points: np.ndarray) -> np.ndarray:
    """Return ``points`` as a finite float array of shape ``(N, d)``."""
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"{name} must have shape (N, d); got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def _as_point(name: str, point: np.ndarray) -> np.ndarray:
    """Return ``point`` as a finite float vector of shape ``(d,)``."""
    arr = np.asarray(point, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D vector; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def algorithm2_max_deviation(path: np.ndarray, reference: np.ndarray) -> float:
    """Maximum deviation ``delta_max`` of one trial, as in the paper's Algorithm 2.

    For every path point ``C(j)`` take the distance to its nearest reference
    point ``Omega(k)``, then the maximum of these over ``j``. This is the two
    inner loops of Algorithm 2, vectorised over ``k`` and chunked over ``j``
    to bound memory; the result is identical to the loops.

    Parameters
    ----------
    path : np.ndarray
        Executed path ``C``, shape ``(N_C, d)``, metres. An empty path gives
        ``0.0``, the algorithm's initial ``e_j``.
    reference : np.ndarray
        Reference path ``Omega``, shape ``(N_Omega, d)`` with ``N_Omega >= 1``, metres.

    Returns
    -------
    float
        ``delta_max`` in metres.
    """
    path = _as_points("path", path)
    reference = _as_points("reference", reference)
    if reference.shape[0] == 0:
        raise ValueError("reference must contain at least one point")
    if path.shape[1] != reference.shape[1]:
        raise ValueError(
            f"path and reference must have the same point dimension; got {path.shape[1]} and {reference.shape[1]}"
        )
    rows = max(1, _CHUNK_ELEMENTS // max(1, reference.size))
    worst_sq = 0.0
    for start in range(0, path.shape[0], rows):
        diff = path[start : start + rows, None, :] - reference[None, :, :]
        nearest_sq = np.einsum("jkd,jkd->jk", diff, diff).min(axis=1)
        worst_sq = max(worst_sq, float(nearest_sq.max()))
    return float(np.sqrt(worst_sq))


def straight_reference(start: np.ndarray, goal: np.ndarray, spacing_m: float = 1e-4) -> np.ndarray:
    """Evenly spaced points on the segment ``start -> goal``, both ends included.

    Used as the reference ``Omega`` of Algorithm 2 for straight-line servoing.
    The gap between consecutive points is at most ``spacing_m``, so Algorithm 2
    over-estimates the exact segment deviation by at most ``spacing_m / 2``.

    Parameters
    ----------
    start, goal : np.ndarray
        Segment end points, shape ``(d,)``, metres.
    spacing_m : float
        Maximum point spacing in metres, finite and ``> 0``.

    Returns
    -------
    np.ndarray
        Shape ``(N_Omega, d)``; a single point when ``start == goal``.
    """
    start = _as_point("start", start)
    goal = _as_point("goal", goal)
    if start.shape != goal.shape:
        raise ValueError(f"start and goal must have the same shape; got {start.shape} and {goal.shape}")
    if not (np.isfinite(spacing_m) and spacing_m > 0.0):
        raise ValueError(f"spacing_m must be finite and > 0 m; got {spacing_m!r}")
    n_points = int(np.ceil(np.linalg.norm(goal - start) / spacing_m)) + 1
    t = np.linspace(0.0, 1.0, n_points)
    return start + t[:, None] * (goal - start)


def segment_max_deviation(path: np.ndarray, start: np.ndarray, goal: np.ndarray) -> float:
    """Exact maximum distance (metres) from path points to segment ``start -> goal``.

    Closed form (clamped orthogonal projection), the limit of
    :func:`algorithm2_max_deviation` with an infinitely dense straight
    reference; kept as an independent check. An empty path gives ``0.0``.
    """
    path = _as_points("path", path)
    start = _as_point("start", start)
    goal = _as_point("goal", goal)
    if not (start.shape == goal.shape == path.shape[1:]):
        raise ValueError(
            f"path points, start and goal must have the same dimension; "
            f"got {path.shape[1]}, {start.size} and {goal.size}"
        )
    if path.shape[0] == 0:
        return 0.0
    axis = goal - start
    length_sq = float(axis @ axis)
    rel = path - start
    t = np.clip(rel @ axis / length_sq, 0.0, 1.0) if length_sq > 0.0 else np.zeros(len(path))
    return float(np.linalg.norm(rel - t[:, None] * axis, axis=1).max())


def e_mean_sigma(deltas: Sequence[float]) -> tuple[float, float]:
    """Mean error ``e_mean`` and ``sigma_servoing`` over trials (paper Alg. 2, Eq.).

    Parameters
    ----------
    deltas : Sequence[float]
        ``delta_max`` of each trial, metres.

    Returns
    -------
    tuple[float, float]
        ``(e_mean, sigma)`` in metres; ``sigma`` uses the ``N - 1``
        denominator, so it is ``nan`` for a single trial, and both are
        ``nan`` for no trials.
    """
    values = np.asarray(deltas, dtype=float)
    if values.ndim != 1:
        raise ValueError(f"deltas must be 1-D; got shape {values.shape}")
    if values.size == 0:
        return float("nan"), float("nan")
    e_mean = float(values.mean())
    if values.size < 2:
        return e_mean, float("nan")
    sigma = float(np.sqrt(np.sum((values - e_mean) ** 2) / (values.size - 1)))
    return e_mean, sigma


def _velocity_pair(v_desired: np.ndarray, other: np.ndarray, other_name: str) -> tuple[np.ndarray, np.ndarray]:
    """Validate two equally shaped ``(N, n)`` velocity arrays."""
    desired = _as_points("v_desired", v_desired)
    other_arr = _as_points(other_name, other)
    if desired.shape != other_arr.shape:
        raise ValueError(
            f"v_desired and {other_name} must have the same shape; got {desired.shape} and {other_arr.shape}"
        )
    return desired, other_arr


def xi(v_desired: np.ndarray, v_achieved: np.ndarray) -> float:
    """Map accuracy ``xi`` (paper §II-F), normalised: mean of ``|v_d/|v_d| - v_a/|v_d||`` over moving rows.

    Dividing both velocities by the desired speed makes ``xi`` dimensionless and comparable
    across the servo's speed schedule (0 is a perfect map, 1 a silent one). Rows with
    ``v_d = 0`` are skipped; NaN when no row moves.

    Parameters
    ----------
    v_desired, v_achieved : np.ndarray
        Desired and achieved task velocities at ``N >= 1`` steps, shape ``(N, n)`` (any unit).

    Returns
    -------
    float
        ``xi``.
    """
    desired, achieved = _velocity_pair(v_desired, v_achieved, "v_achieved")
    if desired.shape[0] == 0:
        raise ValueError("xi needs N > 0 velocity pairs")
    speed = np.linalg.norm(desired, axis=1, keepdims=True)
    moving = speed[:, 0] > 0
    if not moving.any():
        return float("nan")
    return float(np.linalg.norm((desired[moving] - achieved[moving]) / speed[moving], axis=1).mean())


def direction_error_deg(v_desired: np.ndarray, v_achieved: np.ndarray) -> np.ndarray:
    """Per-row angle between desired and achieved velocity, degrees in ``[0, 180]``.

    Uses ``2 atan2(|a - b|, |a + b|)`` on the unit vectors, which stays
    accurate near 0 and 180 deg where ``arccos`` of the dot product does not.

    Parameters
    ----------
    v_desired, v_achieved : np.ndarray
        Velocities, shape ``(N, n)``, any common unit.

    Returns
    -------
    np.ndarray
        Shape ``(N,)``; ``nan`` where either vector has zero norm.
    """
    desired, achieved = _velocity_pair(v_desired, v_achieved, "v_achieved")
    norm_d = np.linalg.norm(desired, axis=1, keepdims=True)
    norm_a = np.linalg.norm(achieved, axis=1, keepdims=True)
    valid = (norm_d[:, 0] > 0.0) & (norm_a[:, 0] > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        unit_d = desired / norm_d
        unit_a = achieved / norm_a
    angle = 2.0 * np.arctan2(np.linalg.norm(unit_d - unit_a, axis=1), np.linalg.norm(unit_d + unit_a, axis=1))
    return np.where(valid, np.rad2deg(angle), np.nan)
