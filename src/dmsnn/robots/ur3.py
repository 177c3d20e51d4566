"""Universal Robots UR3 kinematics from its published DH parameters, and a joint-subset view.

Standard DH (Universal Robots): d1 = 0.1519, a2 = -0.24365, a3 = -0.21325, d4 = 0.11235,
d5 = 0.08535, d6 = 0.0819 m; alpha = (pi/2, 0, 0, pi/2, -pi/2, 0). Frame i follows
T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i). The shipped MJCF (``assets/ur3.xml``) is
built from the same table, so MuJoCo and this module agree to rounding.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .base import JointRanges, check_joint_ranges

__all__ = ["UR3", "UR3_DH", "JointSubset"]

UR3_DH = {
    "d": (0.1519, 0.0, 0.0, 0.11235, 0.08535, 0.0819),
    "a": (0.0, -0.24365, -0.21325, 0.0, 0.0, 0.0),
    "alpha": (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0),
}


class UR3(JointRanges):
    """The 6-joint UR3: ``fk(q)`` is the tool point (flange + ``tool_offset_m`` in the flange frame) in the base
    frame, m."""

    n_joints = 6
    task_dim = 3

    def __init__(
        self,
        joint_ranges_deg: Sequence[Sequence[float]] | None = None,
        tool_offset_m: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        ranges = [[-360.0, 360.0]] * 6 if joint_ranges_deg is None else joint_ranges_deg
        self._ranges_deg, self._ranges_rad = check_joint_ranges(ranges, 6)
        tool = np.asarray(tool_offset_m, dtype=float)
        if tool.shape != (3,) or not np.all(np.isfinite(tool)):
            raise ValueError(f"tool_offset_m must be 3 finite numbers (m); got {tool_offset_m!r}")
        self.tool_offset_m = tool

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be 6 finite joint angles (rad); got {q!r}")
        return q

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Homogeneous transforms of frames 0..6 in the base frame, shape (7, 4, 4)."""
        q = self._check_q(q)
        out = np.empty((7, 4, 4))
        out[0] = np.eye(4)
        for i in range(6):
            ct, st = np.cos(q[i]), np.sin(q[i])
            ca, sa = np.cos(UR3_DH["alpha"][i]), np.sin(UR3_DH["alpha"][i])
            a, d = UR3_DH["a"][i], UR3_DH["d"][i]
            step = np.array(
                [
                    [ct, -st * ca, st * sa, a * ct],
                    [st, ct * ca, -ct * sa, a * st],
                    [0.0, sa, ca, d],
                    [0.0, 0.0, 0.0, 1.0],
                ]
            )
            out[i + 1] = out[i] @ step
        return out

    def fk(self, q: np.ndarray) -> np.ndarray:
        f = self.frames(q)[6]
        return f[:3, :3] @ self.tool_offset_m + f[:3, 3]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Positional geometric Jacobian of the tool point, (3, 6) m/rad: column i = z_i x (p - o_i)."""
        f = self.frames(q)
        p = f[6][:3, :3] @ self.tool_offset_m + f[6][:3, 3]
        return np.stack([np.cross(f[i][:3, 2], p - f[i][:3, 3]) for i in range(6)], axis=1)

    def __repr__(self) -> str:
        return f"UR3(tool_offset_m={self.tool_offset_m.tolist()})"


class JointSubset(JointRanges):
    """A robot seen through some of its joints: the others stay at ``home`` (what the paper's 3/4-DOF UR3 cases do)."""

    def __init__(
        self, robot: UR3, active: Sequence[int], home_rad: Sequence[float], joint_ranges_deg: Sequence[Sequence[float]]
    ) -> None:
        self.robot = robot
        idx = np.asarray(active, dtype=int)
        if (
            idx.ndim != 1
            or idx.size == 0
            or len(set(idx.tolist())) != idx.size
            or idx.min() < 0
            or idx.max() >= robot.n_joints
        ):
            raise ValueError(
                f"active_joints must be distinct joint numbers in [1, {robot.n_joints}]; got {(idx + 1).tolist()}"
            )
        self.active = idx
        self.home = np.asarray(home_rad, dtype=float)
        if self.home.shape != (robot.n_joints,) or not np.all(np.isfinite(self.home)):
            raise ValueError(f"home_deg must be {robot.n_joints} finite angles; got {np.rad2deg(self.home).tolist()}")
        self._ranges_deg, self._ranges_rad = check_joint_ranges(joint_ranges_deg, idx.size)
        self.n_joints = int(idx.size)
        self.task_dim = robot.task_dim

    def full(self, q: np.ndarray) -> np.ndarray:
        """All joint angles for the active ones ``q`` (others at home)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {self.n_joints} finite joint angles (rad); got {q!r}")
        out = self.home.copy()
        out[self.active] = q
        return out

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.robot.fk(self.full(q))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.robot.jacobian(self.full(q))[:, self.active]

    def __repr__(self) -> str:
        return f"JointSubset({self.robot!r}, active={(self.active + 1).tolist()})"
