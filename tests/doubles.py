"""Test doubles shared by the servo-loop tests: an arm whose joints follow the command exactly, and a camera (and
tracker) that sees a planar arm's end effector from above its plane. No simulator."""

from __future__ import annotations

import numpy as np

from dmsnn.robots import PlanarArm
from dmsnn.sensing import CameraIntrinsics, Frame, Observation

INTRINSICS = CameraIntrinsics(640, 480, 300.0, 300.0, 319.5, 239.5)
DEPTH_M = 1.0


class KinematicArm:
    """A RobotArm whose joints follow the commanded velocity exactly; ``seen``: every posture read."""

    def __init__(self, q) -> None:
        self.q = np.array(q, dtype=float)
        self.n_joints = len(self.q)
        self.cmd = np.zeros(self.n_joints)
        self.sent: list[np.ndarray] = []
        self.seen: list[np.ndarray] = []
        self.t = 0.0

    def read_joints(self):
        self.seen.append(self.q.copy())
        return self.q.copy()

    def send_velocity(self, qdot) -> None:
        self.cmd = np.array(qdot, dtype=float)
        self.sent.append(self.cmd.copy())

    def wait(self, duration_s: float) -> None:
        self.q = self.q + self.cmd * duration_s
        self.t += duration_s

    def stop(self) -> None:
        self.cmd = np.zeros(self.n_joints)


class PlaneCamera:
    """A camera looking at the planar arm's plane from ``DEPTH_M``: the marker is the end effector."""

    intrinsics = INTRINSICS

    def __init__(self, robot: PlanarArm, arm: KinematicArm) -> None:
        self.robot, self.arm = robot, arm

    def capture(self) -> Frame:
        return Frame(None, None, INTRINSICS, self.arm.t)

    def observe(self, q) -> Observation:
        p = np.array([*self.robot.fk(q), DEPTH_M])
        u, v = INTRINSICS.project(p)
        return Observation(float(u), float(v), DEPTH_M, p, 0.0)

    def detect(self, frame: Frame) -> Observation:  # the tracker: the true marker
        return self.observe(self.arm.q)
