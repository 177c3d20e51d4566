"""The camera turned about its optical axis after training (``camera_roll``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from ...control.protocol import Trials
from ...errors import ConfigError
from .base import WorldWrapper, finite_number

MAX_ROLL_DEG = 360.0


def movable_camera(world: Trials, wrapper: str) -> Any:
    """The world's camera when it can be moved (a simulated one: ``move_camera``, ``camera_pose``); ConfigError
    naming ``wrapper`` otherwise."""
    camera = getattr(world, "camera", None)
    if not (hasattr(camera, "move_camera") and hasattr(camera, "camera_pose")):
        raise ConfigError(
            f"wrapper {wrapper!r} moves a simulated camera (the camera world's rendered scene); this world's camera "
            f"is {type(camera).__name__}: a real camera is moved by hand"
        )
    return camera


def camera_world_config(cfg: Mapping[str, Any], wrapper: str, where: str) -> None:
    """ConfigError naming ``where`` unless ``cfg``'s trials happen in the camera world."""
    if cfg["world"]["kind"] != "camera":
        raise ConfigError(
            f"{where}: wrapper {wrapper!r} needs a camera world (world.kind = 'camera'), got {cfg['world']['kind']!r}"
        )


class CameraRoll(WorldWrapper):
    """The camera turned by ``roll_deg`` (degrees, right-handed about its optical axis) from where it stands: the
    image turns by -``roll_deg`` about the principal point. The simulated scene renders the turned camera, bit for
    bit what a scene configured with that ``camera.roll_deg`` renders."""

    name = "camera_roll"
    fields = ("roll_deg",)

    def __init__(self, world: Trials, roll_deg: float) -> None:
        super().__init__(world)
        camera = movable_camera(world, self.name)
        self.roll_deg = finite_number(roll_deg, f"{self.name}.roll_deg", -MAX_ROLL_DEG, MAX_ROLL_DEG)
        pose = camera.camera_pose
        camera.move_camera(replace(pose, roll_deg=pose.roll_deg + self.roll_deg))

    @classmethod
    def check(cls, params: Mapping[str, Any], cfg: Mapping[str, Any], where: str) -> None:
        super().check(params, cfg, where)
        camera_world_config(cfg, cls.name, where)
        finite_number(params["roll_deg"], f"{where}: {cls.name}.roll_deg", -MAX_ROLL_DEG, MAX_ROLL_DEG)
