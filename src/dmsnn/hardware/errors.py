"""Exceptions of the hardware adapters, and the lazy import of their optional libraries."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import DmsnnError

INSTALL_HINT = 'pip install -e ".[hardware]"'
LIBUSB_HINT = "pyrealsense2 needs the system's libusb-1.0 (Debian/Ubuntu: apt-get install libusb-1.0-0)"


class HardwareNotInstalled(DmsnnError, ImportError):
    """An optional hardware library (ur_rtde, pyrealsense2) is not installed or cannot be loaded."""


class DeviceNotFound(DmsnnError, LookupError):
    """The requested robot or camera is not connected or not reachable."""


class RobotSafetyStop(DmsnnError, RuntimeError):
    """The robot is in a protective, emergency or other safety stop, or refused a motion command."""


class UnsafeCommand(DmsnnError, ValueError):
    """A joint-velocity command is malformed (wrong shape) or not finite; the arm was stopped."""


def import_extra(module: str) -> ModuleType:
    """Import an optional hardware module, or raise :class:`HardwareNotInstalled` saying how to install it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        if isinstance(exc, ModuleNotFoundError) and exc.name == module:
            raise HardwareNotInstalled(f"{module} is not installed: {INSTALL_HINT}") from exc
        # installed, but it (or a shared library it links against) fails to load
        hint = LIBUSB_HINT if "libusb" in str(exc) else INSTALL_HINT
        raise HardwareNotInstalled(f"{module} cannot be loaded ({exc}): {hint}") from exc
