"""Adapters for the paper's hardware: a UR arm over ur_rtde and a RealSense camera over pyrealsense2.

They implement :class:`dmsnn.sensing.RobotArm` and :class:`dmsnn.sensing.Camera`, so the babbling
recorder and the visual servo loop use them unchanged (docs/hardware.md). This package imports
without the libraries; the constructors load them and say ``pip install -e ".[hardware]"`` when
they are missing.
"""

from .errors import DeviceNotFound, HardwareNotInstalled, RobotSafetyStop, UnsafeCommand
from .realsense import RealSenseCamera
from .rtde import DryRunControl
from .safety import MAX_JOINT_SPEED_RAD_S, clamp_speed, guard_ranges, safe_velocity
from .ur_arm import URArm, URArmOptions

__all__ = [
    "MAX_JOINT_SPEED_RAD_S",
    "DeviceNotFound",
    "DryRunControl",
    "HardwareNotInstalled",
    "RealSenseCamera",
    "RobotSafetyStop",
    "URArm",
    "URArmOptions",
    "UnsafeCommand",
    "clamp_speed",
    "guard_ranges",
    "safe_velocity",
]
