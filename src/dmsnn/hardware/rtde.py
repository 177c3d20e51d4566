"""The RTDE link to a Universal Robots controller: the two ur_rtde interfaces :class:`~dmsnn.hardware.URArm` drives
(as protocols, so that a fake or :class:`DryRunControl` can stand in), the handshake that proves a controller
answers before ur_rtde is called (:func:`probe_rtde`), and the release of a connection that completed too late."""

from __future__ import annotations

import socket
import struct
from collections.abc import Callable
from typing import Any, Protocol

from ..errors import DmsnnError
from ..sensing.arms import format_command
from .errors import DeviceNotFound

RTDE_PORT = 30004  # the controller's RTDE server (UR's RTDE guide)
RTDE_REQUEST_PROTOCOL_VERSION = 86  # package type 'V': payload uint16 version, reply uint8 accepted


class RTDEControl(Protocol):
    """The methods of ``rtde_control.RTDEControlInterface`` that :class:`URArm` calls."""

    def speedJ(self, qd: list[float], acceleration: float = 0.5, time: float = 0.0) -> bool: ...

    def speedStop(self, a: float = 10.0) -> bool: ...

    def setWatchdog(self, min_frequency: float = 10.0) -> bool: ...

    def kickWatchdog(self) -> bool: ...

    def stopScript(self) -> None: ...

    def isConnected(self) -> bool: ...

    def disconnect(self) -> None: ...


class RTDEReceive(Protocol):
    """The methods of ``rtde_receive.RTDEReceiveInterface`` that :class:`URArm` calls."""

    def getActualQ(self) -> list[float]: ...

    def isEmergencyStopped(self) -> bool: ...

    def isProtectiveStopped(self) -> bool: ...

    def getSafetyMode(self) -> int: ...

    def getTimestamp(self) -> float: ...

    def isConnected(self) -> bool: ...

    def disconnect(self) -> None: ...


class DryRunControl:
    """A control interface that moves nothing, for a first run: ``URArm(host, ..., control=DryRunControl())``
    reads the real encoders and safety state, applies every check, and leaves here what it would have sent.

    ``last_command``: the last 6 joint speeds (rad/s) given to speedJ (None before the first);
    ``n_commands``: how many; ``n_stops``: how many speedStop calls. ``log``, when given, receives
    one line per call that would have moved or stopped the robot (``dmsnn servo --dry-run``).
    """

    def __init__(self, log: Callable[[str], None] | None = None) -> None:
        self.last_command: list[float] | None = None
        self.n_commands = 0
        self.n_stops = 0
        self.log = log

    def speedJ(self, qd: list[float], acceleration: float = 0.5, time: float = 0.0) -> bool:
        self.last_command = list(qd)
        self.n_commands += 1
        if self.log is not None:
            self.log(f"dry run: would send speedJ({format_command(qd)}, {acceleration:g} rad/s^2)")
        return True

    def speedStop(self, a: float = 10.0) -> bool:
        self.n_stops += 1
        if self.log is not None:
            self.log(f"dry run: would send speedStop({a:g} rad/s^2)")
        return True

    def setWatchdog(self, min_frequency: float = 10.0) -> bool:
        return True

    def kickWatchdog(self) -> bool:
        return True

    def stopScript(self) -> None:
        """No script was uploaded."""

    def isConnected(self) -> bool:
        """Nothing is connected, and nothing needs to be: no command leaves."""
        return True

    def disconnect(self) -> None:
        """Nothing is connected."""


def probe_rtde(host: str, *, timeout_s: float, port: int = RTDE_PORT) -> None:
    """DeviceNotFound unless ``host`` answers an RTDE protocol-version request on ``port`` within ``timeout_s``.

    Done in Python, before ur_rtde is called: its constructors block with the GIL held, so a peer that accepts the
    connection and says nothing would freeze every thread of this process, the deadline's too."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as link:
            link.settimeout(timeout_s)
            link.sendall(struct.pack(">HBH", 5, RTDE_REQUEST_PROTOCOL_VERSION, 2))
            reply = b""
            while len(reply) < 4:
                chunk = link.recv(4 - len(reply))
                if not chunk:
                    break
                reply += chunk
    except TimeoutError as exc:
        raise DeviceNotFound(
            f"the UR controller at {host} did not answer the RTDE handshake on port {port} within {timeout_s:g} s "
            "(the address answers but is not an RTDE server, or the controller hangs)"
        ) from exc
    except OSError as exc:
        raise DeviceNotFound(
            f"cannot reach the UR controller's RTDE server at {host}:{port} ({exc}): check the network, that the "
            "robot is powered on with brakes released, and that it is in remote control (e-Series)"
        ) from exc
    if len(reply) < 4 or struct.unpack(">HB", reply[:3])[1] != RTDE_REQUEST_PROTOCOL_VERSION:
        raise DeviceNotFound(
            f"{host}:{port} answered {reply!r}, not an RTDE protocol-version reply: not a UR controller"
        )


def release_interface(interface: Any) -> None:
    """Stop the script of an ur_rtde interface (control) and disconnect it, each step tried whatever the other did:
    for an interface whose connection completed after its deadline, which nothing else holds."""
    errors = []
    for name in ("speedStop", "stopScript", "disconnect"):
        call = getattr(interface, name, None)
        if call is not None:
            try:
                call()
            except Exception as exc:  # noqa: BLE001 -- the next step must run; reported together below
                errors.append(f"{name}: {exc!r}")
    if errors:
        raise DmsnnError("releasing a late UR connection failed: " + "; ".join(errors))
