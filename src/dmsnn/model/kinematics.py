"""The arm interface: what a trained model, its trainer and its controllers need of a robot (robots implement it)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Kinematics(Protocol):
    """Forward and differential kinematics of a serial robot.

    Joint angles are in radians, task-space positions in metres. The
    controller only needs ``fk`` and ``jacobian`` to generate babbling data
    (paper eq. 2) and to simulate servoing, so any robot that
    provides them can be plugged in.
    """

    @property
    def n_joints(self) -> int:
        """Number of actuated joints ``m``."""
        ...

    @property
    def task_dim(self) -> int:
        """Dimension ``n`` of the task-space position."""
        ...

    @property
    def joint_ranges_rad(self) -> np.ndarray:
        """Joint limits ``[lo, hi]`` in radians, shape ``(n_joints, 2)``."""
        ...

    def fk(self, q: np.ndarray) -> np.ndarray:
        """End-effector position in metres, shape ``(task_dim,)``."""
        ...

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian ``dx/dq`` in metres per radian, shape ``(task_dim, n_joints)``."""
        ...

    def sample_joints(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` joint vectors uniform in the joint ranges, shape ``(n, n_joints)``."""
        ...

    def in_joint_range(self, q: np.ndarray) -> bool:
        """Whether every joint angle lies within its (closed) range."""
        ...
