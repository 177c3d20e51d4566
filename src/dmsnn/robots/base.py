"""What every robot model shares: the kinematics interface (:class:`~dmsnn.model.kinematics.Kinematics`), how
messages number its joints, a damped pseudo-inverse."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model.kinematics import Kinematics

__all__ = ["Kinematics", "joint_numbers", "regularized_pinv"]


def joint_numbers(robot: Kinematics) -> list[int]:
    """How messages number the controlled joints: a joint subset's numbers in the whole arm (``robot.active`` + 1,
    the UR numbering), else 1, 2, ... in the robot's joint order."""
    active = getattr(robot, "active", None)
    return [int(k) + 1 for k in (active if active is not None else range(robot.n_joints))]


def regularized_pinv(jac: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """Damped least-squares pseudo-inverse ``J^T (J J^T + eps I)^-1``.

    The paper adds ``1e-5`` to the determinant of the square 2-DOF Jacobian
    near singular configurations so joint velocities stay bounded; this
    generalises that to non-square ``J`` (``m >= n``). Each singular value
    ``s`` of ``J`` maps to ``s / (s**2 + eps)``, so the result tends to
    ``np.linalg.pinv(jac)`` away from singularities and its spectral norm is
    at most ``1 / (2 sqrt(eps))`` everywhere.

    Parameters
    ----------
    jac : np.ndarray
        Jacobian, shape ``(n, m)``.
    eps : float
        Damping, finite and ``>= 0`` (units of ``J`` squared); ``0`` gives the
        exact right pseudo-inverse of a full-row-rank ``J``.

    Returns
    -------
    np.ndarray
        Shape ``(m, n)``.
    """
    jac = np.asarray(jac, dtype=float)
    if jac.ndim != 2 or jac.size == 0:
        raise ValueError(f"jac must be a non-empty 2-D array; got shape {jac.shape}")
    if not np.all(np.isfinite(jac)):
        raise ValueError("jac must contain only finite values")
    if not (np.isfinite(eps) and eps >= 0.0):
        raise ValueError(f"eps must be finite and >= 0; got {eps!r}")
    gram = jac @ jac.T + eps * np.eye(jac.shape[0])
    # gram is symmetric, so solve(gram, J).T == J^T gram^-1.
    return np.linalg.solve(gram, jac).T


MAX_ABS_RANGE_DEG = 360.0


def check_joint_ranges(joint_ranges_deg: Sequence[Sequence[float]], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate ``n`` [lo, hi] pairs in degrees (finite, lo < hi, within ±360); return read-only (deg, rad) arrays."""
    try:
        ranges = np.array(joint_ranges_deg, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"joint_ranges_deg must be {n} [lo, hi] pairs; got {joint_ranges_deg!r}") from exc
    if ranges.shape != (n, 2):
        raise ValueError(
            f"joint_ranges_deg must be {n} [lo, hi] pairs (one per joint, i.e. one per link for a planar "
            f"arm); got shape {ranges.shape}"
        )
    lim = MAX_ABS_RANGE_DEG
    if not np.all(np.isfinite(ranges) & (np.abs(ranges) <= lim)):
        raise ValueError(
            f"joint_ranges_deg must be finite and within [-{lim:g}, {lim:g}] deg; got {joint_ranges_deg!r}"
        )
    if not np.all(ranges[:, 0] < ranges[:, 1]):
        raise ValueError(f"joint_ranges_deg pairs must satisfy lo < hi; got {joint_ranges_deg!r}")
    rad = np.deg2rad(ranges)
    ranges.setflags(write=False)
    rad.setflags(write=False)
    return ranges, rad


def box_around(
    home_deg: np.ndarray, limits_deg: np.ndarray, half_range_deg: object, names: Sequence[str]
) -> np.ndarray:
    """[lo, hi] per joint (deg): ``half_range_deg`` around the home posture, cut to the joint limits, shape (n, 2).

    ``names`` name the joints in the error raised when home lies outside a joint's limits.
    """
    half = half_range_deg
    if isinstance(half, bool) or not isinstance(half, (int, float)) or not 0 < half <= 180:
        raise ValueError(f"robot.half_range_deg must be a number in (0, 180] deg, got {half!r}")
    outside = (home_deg < limits_deg[:, 0]) | (home_deg > limits_deg[:, 1])
    if np.any(outside):
        k = int(np.argmax(outside))
        raise ValueError(
            f"the home posture puts joint {names[k]} at {home_deg[k]:g} deg, outside the model's limits "
            f"{limits_deg[k].tolist()} deg"
        )
    lo = np.maximum(home_deg - half, limits_deg[:, 0])
    hi = np.minimum(home_deg + half, limits_deg[:, 1])
    return np.stack([lo, hi], axis=1)


class JointRanges:
    """Shared joint-range behaviour of the arms: each sets ``n_joints`` and ``_ranges_rad`` (n_joints, 2)."""

    n_joints: int
    _ranges_rad: np.ndarray

    @property
    def joint_ranges_rad(self) -> np.ndarray:
        """``[lo, hi]`` per joint in radians, shape ``(n_joints, 2)``, read-only."""
        return self._ranges_rad

    def sample_joints(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` joint vectors (rad) uniform in the ranges, shape ``(n, n_joints)``."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be an integer >= 0; got {n!r}")
        lo, hi = self._ranges_rad[:, 0], self._ranges_rad[:, 1]
        return rng.uniform(lo, hi, size=(int(n), self.n_joints))

    def in_joint_range(self, q: np.ndarray) -> bool:
        """Whether every angle of ``q`` (rad) is in its closed range (NaN is not)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"q must have shape ({self.n_joints},); got {q.shape}")
        lo, hi = self._ranges_rad[:, 0], self._ranges_rad[:, 1]
        return bool(np.all((q >= lo) & (q <= hi)))
