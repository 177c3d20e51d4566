"""The camera moved to another place after training (``camera_move``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from ...control.protocol import Trials
from ...errors import ConfigError
from .base import WorldWrapper, point
from .camera_roll import camera_world_config, movable_camera

MAX_COORDINATE_M = 100.0  # as the config's camera.pos_m


def _pose_fields(params: Mapping[str, Any], where: str) -> tuple[np.ndarray, np.ndarray]:
    pos = np.array(point(params["pos_m"], f"{where}camera_move.pos_m", MAX_COORDINATE_M))
    look_at = np.array(point(params["look_at_m"], f"{where}camera_move.look_at_m", MAX_COORDINATE_M))
    if np.linalg.norm(np.cross(look_at - pos, (0.0, 0.0, 1.0))) < 1e-9:
        raise ConfigError(f"{where}camera_move: look_at_m - pos_m must not be vertical (nor 0), got {look_at - pos}")
    return pos, look_at


class CameraMove(WorldWrapper):
    """The camera put at ``pos_m`` looking at ``look_at_m`` (world frame, m), keeping its roll. The simulated scene
    renders the moved camera, bit for bit what a scene configured with that ``camera.pos_m`` and
    ``camera.look_at_m`` renders."""

    name = "camera_move"
    fields = ("pos_m", "look_at_m")

    def __init__(self, world: Trials, pos_m: Any, look_at_m: Any) -> None:
        super().__init__(world)
        camera = movable_camera(world, self.name)
        self.pos_m, self.look_at_m = _pose_fields({"pos_m": pos_m, "look_at_m": look_at_m}, "")
        camera.move_camera(replace(camera.camera_pose, pos_m=self.pos_m, look_at_m=self.look_at_m))

    @classmethod
    def check(cls, params: Mapping[str, Any], cfg: Mapping[str, Any], where: str) -> None:
        super().check(params, cfg, where)
        camera_world_config(cfg, cls.name, where)
        _pose_fields(params, f"{where}: ")
