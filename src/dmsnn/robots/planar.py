"""Planar serial arm with revolute joints (the paper's §III-B robot, any link count)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .base import JointRanges, check_joint_ranges

__all__ = ["PlanarArm"]


class PlanarArm(JointRanges):
    """Planar arm whose link ``k`` points at absolute angle ``q[0] + ... + q[k]``.

    Implements :class:`dmsnn.robots.base.Kinematics` with ``task_dim = 2``
    (end-effector ``x, y`` in metres, base at the origin). With two links the
    Jacobian is exactly the matrix of the paper's §III-B.

    Parameters
    ----------
    link_lengths_m : Sequence[float]
        Link lengths in metres, at least 2, each finite and ``> 0``.
    joint_ranges_deg : Sequence[Sequence[float]]
        One ``[lo, hi]`` pair in degrees per link, finite, ``lo < hi``,
        within ``[-360, 360]``.
    """

    def __init__(
        self,
        link_lengths_m: Sequence[float],
        joint_ranges_deg: Sequence[Sequence[float]],
    ) -> None:
        try:
            lengths = np.array(link_lengths_m, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"link_lengths_m must be a list of numbers; got {link_lengths_m!r}") from exc
        if lengths.ndim != 1 or lengths.size < 2:
            raise ValueError(f"link_lengths_m must be a flat list of at least 2 lengths; got {link_lengths_m!r}")
        if not np.all(np.isfinite(lengths) & (lengths > 0.0)):
            raise ValueError(f"link_lengths_m must all be finite and > 0 m; got {link_lengths_m!r}")
        lengths.setflags(write=False)
        self._ranges_deg, self._ranges_rad = check_joint_ranges(joint_ranges_deg, lengths.size)
        self._lengths = lengths

    @property
    def n_joints(self) -> int:
        """Number of revolute joints (one per link)."""
        return int(self._lengths.size)

    @property
    def task_dim(self) -> int:
        """Task space is the plane: end-effector ``(x, y)``."""
        return 2

    @property
    def link_lengths_m(self) -> np.ndarray:
        """Link lengths in metres, read-only, shape ``(n_joints,)``."""
        return self._lengths

    @property
    def joint_ranges_deg(self) -> np.ndarray:
        """Joint limits in degrees, read-only, shape ``(n_joints, 2)``."""
        return self._ranges_deg

    @property
    def workspace_reach_m(self) -> float:
        """Maximum reach from the base in metres (sum of link lengths)."""
        return float(self._lengths.sum())

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        """Return ``q`` as a float array of shape ``(n_joints,)``, finite."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"q must have shape ({self.n_joints},); got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"q must be finite (rad); got {q}")
        return q

    def fk(self, q: np.ndarray) -> np.ndarray:
        """End-effector position ``(x, y)`` in metres for joint angles ``q`` (rad)."""
        phi = np.cumsum(self._check_q(q))
        return np.array([self._lengths @ np.cos(phi), self._lengths @ np.sin(phi)])

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Base, every joint and the end effector, shape ``(n_joints + 1, 2)`` in metres (for drawing)."""
        phi = np.cumsum(self._check_q(q))
        steps = self._lengths[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
        return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])

    def fk_batch(self, q_batch: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`fk`: shape ``(n, n_joints)`` rad -> ``(n, 2)`` m."""
        q_batch = np.asarray(q_batch, dtype=float)
        if q_batch.ndim != 2 or q_batch.shape[1] != self.n_joints:
            raise ValueError(f"q_batch must have shape (n, {self.n_joints}); got {q_batch.shape}")
        if not np.all(np.isfinite(q_batch)):
            raise ValueError("q_batch must be finite (rad)")
        phi = np.cumsum(q_batch, axis=1)
        return np.stack([np.cos(phi) @ self._lengths, np.sin(phi) @ self._lengths], axis=1)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian ``d(x, y)/dq`` in m/rad, shape ``(2, n_joints)``.

        Joint ``k`` rotates links ``k..n-1``, so column ``k`` is
        ``sum_{i>=k} l_i (-sin phi_i, cos phi_i)`` with ``phi_i`` the absolute
        angle of link ``i``.
        """
        phi = np.cumsum(self._check_q(q))
        tail_x = np.cumsum((self._lengths * np.cos(phi))[::-1])[::-1]
        tail_y = np.cumsum((self._lengths * np.sin(phi))[::-1])[::-1]
        return np.stack([-tail_y, tail_x])

    def __repr__(self) -> str:
        return f"PlanarArm(link_lengths_m={self._lengths.tolist()}, joint_ranges_deg={self._ranges_deg.tolist()})"
