"""Test doubles shared by tests in several folders (tests/ is on pytest's ``pythonpath``: ``from doubles import``):

- an arm whose joints follow the command exactly, and a camera (and tracker) that sees a planar arm's end effector
  from above its plane (the servo loops; no simulator);
- the two ur_rtde interfaces (``FakeControl``, ``FakeReceive``, and ``KinematicUR3``, both as one ideal arm), for
  dmsnn.hardware.URArm and the loops that drive it;
- a Dask scheduler address that accepts connections and never answers (``fake_scheduler``).
"""

from __future__ import annotations

import contextlib
import socket
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from dmsnn.cli import main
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


# The paper's planar task (ur3-planar preset): joints 2, 3, 4 = 0-based 1, 2, 3.
JOINTS = [1, 2, 3]
RANGES_DEG = [[-180.0, -90.0], [-45.0, 0.0], [90.0, 180.0]]
RANGES_RAD = np.deg2rad(RANGES_DEG)
HOME_RAD = np.deg2rad([0.0, -135.0, -20.0, 135.0, -90.0, 0.0])  # inside every range
LIMIT = 0.5  # rad/s


class FakeControl:
    """Double of rtde_control.RTDEControlInterface: records calls; ``speedj_ok`` scripts speedJ's reply."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self.speedj_ok = True
        self.connected = True

    def speedJ(self, qd: list[float], acceleration: float = 0.5, time: float = 0.0) -> bool:
        self.calls.append(("speedJ", list(qd), acceleration, time))
        return self.speedj_ok

    def speedStop(self, a: float = 10.0) -> bool:
        self.calls.append(("speedStop", a))
        return True

    def setWatchdog(self, min_frequency: float = 10.0) -> bool:
        self.calls.append(("setWatchdog", min_frequency))
        return True

    def kickWatchdog(self) -> bool:
        self.calls.append(("kickWatchdog",))
        return True

    def stopScript(self) -> None:
        self.calls.append(("stopScript",))

    def isConnected(self) -> bool:
        return self.connected

    def disconnect(self) -> None:
        self.calls.append(("disconnect",))

    def names(self) -> list[str]:
        return [c[0] for c in self.calls]

    def count(self, name: str) -> int:
        return self.names().count(name)

    def speedj(self) -> list[np.ndarray]:
        """Every joint-speed vector (6, rad/s) that reached speedJ."""
        return [np.array(c[1]) for c in self.calls if c[0] == "speedJ"]


class FakeReceive:
    """Double of rtde_receive.RTDEReceiveInterface: scripted joint angles (rad) and safety state; a live stream
    (``stamp`` advances by one 125 Hz period per read) until ``frozen`` is set, as when the stream stops."""

    def __init__(self, q: np.ndarray = HOME_RAD) -> None:
        self.q = np.array(q, dtype=float)
        self.emergency = False
        self.protective = False
        self.safety_mode = 1  # NORMAL
        self.disconnected = False
        self.connected = True
        self.stamp = 100.0  # s since the controller started
        self.frozen = False

    def getActualQ(self) -> list[float]:
        return self.q.tolist()

    def isEmergencyStopped(self) -> bool:
        return self.emergency

    def isProtectiveStopped(self) -> bool:
        return self.protective

    def getSafetyMode(self) -> int:
        return self.safety_mode

    def getTimestamp(self) -> float:
        if not self.frozen:
            self.stamp += 0.008
        return self.stamp

    def isConnected(self) -> bool:
        return self.connected

    def disconnect(self) -> None:
        self.disconnected = True


class KinematicUR3(FakeControl, FakeReceive):
    """Both RTDE interfaces of an ideal velocity-tracking UR3: ``sleep(dt)`` integrates the last speedJ."""

    def __init__(self, q: np.ndarray) -> None:
        FakeControl.__init__(self)
        FakeReceive.__init__(self, q)
        self.qd = np.zeros(6)
        self.t = 0.0

    def speedJ(self, qd: list[float], acceleration: float = 0.5, time: float = 0.0) -> bool:
        self.qd = np.array(qd)
        return super().speedJ(qd, acceleration, time)

    def speedStop(self, a: float = 10.0) -> bool:
        self.qd = np.zeros(6)
        return super().speedStop(a)

    def sleep(self, dt: float) -> None:
        self.q += self.qd * dt
        self.t += dt

    def clock(self) -> float:
        return self.t


@contextlib.contextmanager
def fake_scheduler(greet: Callable[[socket.socket], None] = lambda conn: None) -> Iterator[str]:
    """A TCP server on localhost that accepts every connection, keeps it open and ``greet``s it (says nothing by
    default); yields its address as ``tcp://127.0.0.1:PORT`` and closes everything on leaving."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held: list[socket.socket] = []

    def serve() -> None:
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            greet(conn)

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for conn in held:
            conn.close()


def sweep_at(address: str, tmp_path: Path) -> int:
    """The exit code of a one-run sweep sent to ``--scheduler address``."""
    args = ["sweep", "planar2dof", "--grid", "network.layout=separate", "--scheduler", address, "--out"]
    return main([*args, str(tmp_path / "s")])
