"""``--robot sim|ur:HOST`` and ``--camera sim|realsense[:SERIAL]``: the arm and camera a command runs on.

``sim`` is the MuJoCo scene (:mod:`.scene`); ``ur:HOST`` a ``URArm`` of the config's
``robot.active_joints`` with ``robot.joint_ranges_deg`` and ``hardware.max_joint_speed_rad_s``;
``realsense[:SERIAL]`` a ``RealSenseCamera`` at the config's ``camera.width`` x ``camera.height``.
A dry run reads every sensor and sends no motion: the simulated arm is wrapped in
:class:`~dmsnn.sensing.DryRunArm`, the UR gets a ``DryRunControl`` (no control connection is made;
its safety checks still run), and each command that would have been sent is logged.
"""

from __future__ import annotations

import ipaddress
import re
from collections.abc import Callable, Iterator, Mapping
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any

from ...errors import ConfigError
from ...robots import Kinematics
from ...sensing import Camera, DryRunArm, RobotArm
from .scene import make_scene

_LABEL = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")
_SERIAL = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def _valid_host(host: str) -> bool:
    """An IPv4/IPv6 address or an RFC 1123 host name (a dotted-number name must be a valid IPv4 address)."""
    try:
        ipaddress.ip_address(host)
        return True
    except ValueError:
        pass
    labels = host.rstrip(".").split(".")
    if len(host) > 253 or not all(_LABEL.match(x) for x in labels):
        return False
    return not all(x.isdigit() for x in labels)


@dataclass(frozen=True)
class DeviceChoice:
    """What ``--robot`` and ``--camera`` asked for: kinds ``sim`` / ``ur`` and ``sim`` / ``realsense``."""

    robot: str = "sim"
    host: str | None = None
    camera: str = "sim"
    serial: str | None = None

    @property
    def simulated(self) -> bool:
        return self.robot == "sim"

    def describe(self) -> str:
        arm = "the MuJoCo arm" if self.simulated else f"the UR at {self.host}"
        cam = "its rendered camera" if self.camera == "sim" else f"RealSense {self.serial or '(the only one)'}"
        return f"{arm}, {cam}"


def parse_devices(robot: str | None, camera: str | None) -> DeviceChoice:
    """Check ``--robot`` and ``--camera`` (None: ``sim``); ConfigError naming the flag."""
    robot, camera = robot or "sim", camera or "sim"
    kind, _, host = robot.partition(":")
    if robot != "sim" and not (kind == "ur" and _valid_host(host)):
        raise ConfigError(f"--robot must be sim or ur:HOST (HOST the robot's IP address or host name); got {robot!r}")
    ckind, sep, serial = camera.partition(":")
    if camera != "sim" and not (ckind == "realsense" and (not sep or _SERIAL.match(serial))):
        raise ConfigError(
            f"--camera must be sim, realsense or realsense:SERIAL (SERIAL as rs-enumerate-devices prints it); "
            f"got {camera!r}"
        )
    if (robot == "sim") != (camera == "sim"):
        raise ConfigError(
            f"--robot {robot} with --camera {camera}: the simulated camera sees only the simulated arm, "
            "and the real camera only the real one; use both sim, or ur:HOST with realsense"
        )
    return DeviceChoice(kind, host or None, ckind, serial or None)


@dataclass
class Devices:
    """An open arm (of the controlled joints) and camera; ``scene`` is the MuJoCo scene when simulated (its
    ground truth is for reports only)."""

    arm: RobotArm
    camera: Camera
    scene: Any = None


@contextmanager
def open_devices(
    cfg: Mapping[str, Any],
    choice: DeviceChoice,
    robot: Kinematics,
    dry_run: bool = False,
    log: Callable[[str], None] = print,
) -> Iterator[Devices]:
    """The arm and camera of ``choice`` for ``cfg``'s task, closed (the arm stopped) on leaving the block."""
    with ExitStack() as stack:
        if choice.simulated:
            scene = make_scene(cfg)
            stack.callback(scene.close)
            yield Devices(DryRunArm(scene, log) if dry_run else scene, scene, scene)
            return
        if getattr(robot, "active", None) is None:
            raise ConfigError(
                '--robot ur:HOST drives a UR by its joint numbers: it needs robot.kind = "ur3" '
                f"(robot.active_joints), not {cfg['robot']['kind']!r}"
            )
        from ...hardware import DryRunControl, RealSenseCamera, URArm

        ur = stack.enter_context(
            URArm(
                choice.host,
                robot.active.tolist(),
                max_joint_speed_rad_s=cfg["hardware"]["max_joint_speed_rad_s"],
                joint_ranges_deg=cfg["robot"]["joint_ranges_deg"],
                control=DryRunControl(log) if dry_run else None,
            )
        )
        cam = stack.enter_context(
            RealSenseCamera(choice.serial, width=cfg["camera"]["width"], height=cfg["camera"]["height"])
        )
        yield Devices(ur, cam)
