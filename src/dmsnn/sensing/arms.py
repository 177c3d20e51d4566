"""Views of a :class:`RobotArm`: the controlled joints of a whole arm, and a dry run that sends nothing.

The babbling recorder, the motion to a start posture and the visual servo loop talk to an arm
of the controlled joints only, as ``dmsnn.hardware.URArm`` is. :class:`ArmSubset` gives any
whole arm (the MuJoCo UR3, a test double) that shape: the other joints are commanded 0 rad/s,
so they hold their angles, as ``URArm`` commands them. :class:`DryRunArm` reads the sensors of
the arm it wraps and logs each command instead of sending it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .camera import RobotArm


def format_command(qdot: np.ndarray) -> str:
    """Joint velocities (rad/s) as one short line, e.g. ``[+0.1000, -0.0500] rad/s``."""
    return "[" + ", ".join(f"{v:+.4f}" for v in np.asarray(qdot, float)) + "] rad/s"


class ArmSubset:
    """The ``joints`` (0-based indices into ``arm``) of a whole arm, as a :class:`RobotArm` of those joints.

    ``read_joints`` returns their angles (rad) in the order of ``joints``; ``send_velocity`` takes
    their velocities (rad/s) and commands every other joint 0 rad/s.
    """

    def __init__(self, arm: RobotArm, joints: Sequence[int]) -> None:
        idx = np.asarray(joints, dtype=int)
        if idx.ndim != 1 or idx.size == 0 or len(set(idx.tolist())) != idx.size or idx.min() < 0:
            raise ValueError(f"joints must be distinct 0-based indices; got {list(joints)}")
        if idx.max() >= arm.n_joints:
            raise ValueError(f"joint index {int(idx.max())} is beyond the arm's {arm.n_joints} joints")
        self.arm = arm
        self.joints = idx
        self.n_joints = int(idx.size)

    def read_joints(self) -> np.ndarray:
        return np.asarray(self.arm.read_joints(), dtype=float)[self.joints]

    def send_velocity(self, qdot: np.ndarray) -> None:
        qd = np.asarray(qdot, dtype=float)
        if qd.shape != (self.n_joints,):
            raise ValueError(f"qdot must hold {self.n_joints} joint velocities (rad/s); got shape {qd.shape}")
        full = np.zeros(self.arm.n_joints)
        full[self.joints] = qd
        self.arm.send_velocity(full)

    def wait(self, duration_s: float) -> None:
        self.arm.wait(duration_s)

    def stop(self) -> None:
        self.arm.stop()


class DryRunArm:
    """Reads ``arm``'s encoders and lets time pass, but sends nothing: each command goes to ``log``.

    ``commands``: every velocity it was given (rad/s), in order; ``n_stops``: how many stops.
    """

    def __init__(self, arm: RobotArm, log: Callable[[str], None] = print) -> None:
        self.arm = arm
        self.n_joints = arm.n_joints
        self.log = log
        self.commands: list[np.ndarray] = []
        self.n_stops = 0

    def read_joints(self) -> np.ndarray:
        return self.arm.read_joints()

    def send_velocity(self, qdot: np.ndarray) -> None:
        qd = np.array(qdot, dtype=float)
        if qd.shape != (self.n_joints,) or not np.all(np.isfinite(qd)):
            raise ValueError(f"qdot must be {self.n_joints} finite joint velocities (rad/s); got {qdot!r}")
        self.commands.append(qd)
        self.log(f"dry run: would send {format_command(qd)}")

    def wait(self, duration_s: float) -> None:
        self.arm.wait(duration_s)

    def stop(self) -> None:
        self.n_stops += 1
        self.log("dry run: would stop")
