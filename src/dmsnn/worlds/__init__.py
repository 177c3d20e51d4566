"""Worlds: where trials happen. One per ``world.kind``, picked once by :func:`make_world`:

- :mod:`.kinematic`: a robot's own forward kinematics and Jacobian (any ``[robot]``);
- :mod:`.camera`: an arm seen by an RGB-D camera, rendered in MuJoCo or real (UR3 + RealSense);
- :mod:`.cable`: a deformable cable shaped by a gripper and seen by a camera, servoed by its shape (docs/shape.md);
- :mod:`.perturbations`: changes to a world after training (the camera turned or moved, a longer tool).

Each world answers the commands (:class:`~.base.World`) and runs its trials through
:func:`dmsnn.control.run_targets`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError
from .base import ServoRequest, World
from .cable.world import CableWorld, with_cable
from .camera import CameraTrials, CameraWorld, ServoTask
from .kinematic import (
    KinematicTrials,
    KinematicWorld,
    make_controller,
    run_protocol,
    servo_report,
    servo_table,
    train_and_servo,
)

WORLDS: dict[str, type[KinematicWorld] | type[CameraWorld] | type[CableWorld]] = {
    w.kind: w for w in (KinematicWorld, CameraWorld, CableWorld)
}


def make_world(cfg: Mapping[str, Any]) -> World:
    """The world of a validated config (``world.kind``)."""
    kind = cfg["world"]["kind"]
    if kind not in WORLDS:
        raise ConfigError(f"world.kind must be one of {sorted(WORLDS)}; got {kind!r}")
    return WORLDS[kind](cfg)


__all__ = [
    "WORLDS",
    "CableWorld",
    "CameraTrials",
    "CameraWorld",
    "KinematicTrials",
    "KinematicWorld",
    "ServoRequest",
    "ServoTask",
    "World",
    "make_controller",
    "make_world",
    "run_protocol",
    "servo_report",
    "servo_table",
    "train_and_servo",
    "with_cable",
]
