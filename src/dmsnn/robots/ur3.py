"""The Universal Robots UR3 as a DH table (``dh_models.toml``), and a joint-subset view of any arm.

Standard DH (Universal Robots): d1 = 0.1519, a2 = -0.24365, a3 = -0.21325, d4 = 0.11235,
d5 = 0.08535, d6 = 0.0819 m; alpha = (90, 0, 0, 90, -90, 0) deg. The shipped MJCF
(``assets/ur3.xml``) is built from the same table, so MuJoCo and this module agree to rounding.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np

from .arm_file import ArmFile, arm_file_of
from .base import JointRanges, Kinematics, check_joint_ranges
from .dh import DHArm, dh_model

__all__ = ["UR3", "JointSubset"]


class UR3(DHArm):
    """The 6-joint UR3: ``fk(q)`` is the tool point (flange + ``tool_offset_m`` in the flange frame) in the base
    frame, m."""

    def __init__(
        self,
        joint_ranges_deg: Sequence[Sequence[float]] | None = None,
        tool_offset_m: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        super().__init__(dh_model("ur3")[0], joint_ranges_deg, tool_offset_m)

    def arm_file(self) -> ArmFile:
        """The shipped MJCF (``assets/ur3.xml``, joints j1..j6, the flange site), the marker at the tool point."""
        path = Path(str(resources.files("dmsnn.robots").joinpath("assets/ur3.xml")))
        x, y, z = (float(v) for v in self.tool_offset_m)
        return ArmFile(path, tuple(f"j{k}" for k in range(1, 7)), site="flange", tool_offset_m=(x, y, z))

    def __repr__(self) -> str:
        return f"UR3(tool_offset_m={self.tool_offset_m.tolist()})"


class JointSubset(JointRanges):
    """A robot seen through some of its joints: the others stay at ``home`` (what the paper's 3/4-DOF UR3 cases do)."""

    def __init__(
        self,
        robot: Kinematics,
        active: Sequence[int],
        home_rad: Sequence[float],
        joint_ranges_deg: Sequence[Sequence[float]],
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

    def arm_file(self) -> ArmFile | None:
        """The whole arm's model file with the active joints controlled and every joint's home set (None when the
        arm has no model file)."""
        whole = arm_file_of(self.robot)
        if whole is None:
            return None
        return replace(
            whole,
            joints=tuple(whole.joints[k] for k in self.active),
            joint_home=(*whole.joint_home, *zip(whole.joints, self.home.tolist())),
        )

    def __repr__(self) -> str:
        return f"JointSubset({self.robot!r}, active={(self.active + 1).tolist()})"
