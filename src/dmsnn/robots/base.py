"""What every robot model shares: the kinematics interface (:class:`~dmsnn.model.kinematics.Kinematics`), how
messages number its joints, a damped pseudo-inverse."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model.kinematics import Kinematics

__all__ = ["Kinematics", "joint_numbers", "link_points", "regularized_pinv"]


def joint_numbers(robot: Kinematics) -> list[int]:
    """How messages number the controlled joints: a joint subset's numbers in the whole arm (``robot.active`` + 1,
    the UR numbering), else 1, 2, ... in the robot's joint order."""
    active = getattr(robot, "active", None)
    return [int(k) + 1 for k in (active if active is not None else range(robot.n_joints))]


def link_points(robot: Kinematics, q: np.ndarray) -> np.ndarray:
    """The arm at joint angles ``q`` (rad) as a chain of points (k, task_dim), m, for drawing: base, joints and end
    effector where the model has them (a planar arm's ``joint_positions``, a DH arm's ``frames`` and tool point, a
    joint subset's whole arm with the other joints at home), else the base and the end effector."""
    if hasattr(robot, "full") and hasattr(robot, "robot"):  # a JointSubset: the whole arm it moves
        return link_points(robot.robot, robot.full(q))
    if hasattr(robot, "joint_positions"):
        return np.asarray(robot.joint_positions(q), dtype=float)
    if hasattr(robot, "frames"):
        return np.vstack([robot.frames(q)[:, :3, 3], robot.fk(q)])
    return np.vstack([np.zeros(robot.task_dim), robot.fk(q)])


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


MIN_GAIN_M_PER_RAD = 1e-6  # the Jacobian's largest singular value at each checked posture must be above this
MIN_TRAVEL_M = 1e-6  # the tool's positions at the checked postures must spread wider than this along some axis
MAX_REACH_M = 100.0  # the tool's distance from the base origin (m) and its speed about any joint (m/rad), at most


def check_postures(ranges_rad: np.ndarray) -> np.ndarray:
    """The postures a built robot is checked at (rad), deterministic and 2 n + 3 of them for n joints: the joint
    box's centre, each joint alone at either end of its range (the others at the centre), and the two corners
    with every joint at its low or at its high end. Shape (2 n + 3, n)."""
    lo, hi = ranges_rad[:, 0], ranges_rad[:, 1]
    centre = (lo + hi) / 2
    one_at = [np.where(np.arange(len(lo)) == k, end, centre) for k in range(len(lo)) for end in (lo, hi)]
    return np.array([centre, *one_at, lo, hi])


def check_moves(robot: Kinematics, what: str) -> None:
    """Refuse a robot (``what`` names it) whose forward kinematics or Jacobian is not finite at a posture of
    :func:`check_postures`, whose tool lies or moves beyond MAX_REACH_M there (a body at 1e308 is finite, and
    overflows in training), or whose tool does not move with its joints: such an arm (links of zero length, a
    body at NaN) would fail deep in training, or train and servo to a perfect score without moving."""
    points = []
    for q in check_postures(robot.joint_ranges_rad):
        x, jac = robot.fk(q), robot.jacobian(q)
        at = f"at joints {np.rad2deg(q).round(3).tolist()} deg"
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(jac))):
            raise ValueError(f"{what}: its forward kinematics or Jacobian is not finite {at} (a length of NaN?)")
        if max(np.abs(x).max(), np.abs(jac).max()) > MAX_REACH_M:
            raise ValueError(
                f"{what}: the tool lies {np.abs(x).max():.3g} m from the base along an axis and moves up to "
                f"{np.abs(jac).max():.3g} m/rad {at}, beyond the {MAX_REACH_M:g} m of a robot arm (a huge length?)"
            )
        gain = float(np.linalg.norm(jac, 2))  # the largest singular value, m/rad
        if not gain > MIN_GAIN_M_PER_RAD:
            raise ValueError(
                f"{what}: the tool does not move when the joints move {at} (the Jacobian's largest singular value "
                f"is {gain:.3g} m/rad, must be above {MIN_GAIN_M_PER_RAD:g}): links of zero length?"
            )
        points.append(x)
    travel = float(np.ptp(points, axis=0).max())
    if not travel > MIN_TRAVEL_M:
        raise ValueError(
            f"{what}: the tool stays within {travel:.3g} m over the joint ranges (must move more than "
            f"{MIN_TRAVEL_M:g} m): links of zero length or ranges too narrow?"
        )
