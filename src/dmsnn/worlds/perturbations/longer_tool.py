"""The arm's last link (its tool) made longer after training (``longer_tool``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from ...control.protocol import Trials
from ...errors import ConfigError
from ...robots import PlanarArm
from ..kinematic import KinematicTrials
from .base import WorldWrapper, finite_number

MAX_EXTRA_M = 10.0


class LongerTool(WorldWrapper):
    """A kinematic world's planar arm with its last link ``extra_m`` longer (m; negative: shorter, the link stays
    longer than 0). Trials and targets (``robot``) are the longer arm's; the model keeps what it learned on the
    shorter one."""

    name = "longer_tool"
    fields = ("extra_m",)

    def __init__(self, world: Trials, extra_m: float) -> None:
        inner = world.unwrapped if isinstance(world, WorldWrapper) else world
        robot = getattr(world, "robot", None)
        if not isinstance(inner, KinematicTrials) or not isinstance(robot, PlanarArm):
            raise ConfigError(
                f"wrapper {self.name!r} lengthens a planar arm of the kinematic world; got {type(robot).__name__} "
                f"in {type(inner).__name__}"
            )
        self.extra_m = finite_number(extra_m, f"{self.name}.extra_m", -MAX_EXTRA_M, MAX_EXTRA_M)
        lengths = robot.link_lengths_m.copy()
        lengths[-1] += self.extra_m
        if lengths[-1] <= 0.0:
            raise ConfigError(
                f"{self.name}.extra_m = {extra_m} leaves the last link {lengths[-1]:g} m long (must be > 0)"
            )
        super().__init__(replace(inner, robot=PlanarArm(lengths.tolist(), robot.joint_ranges_deg.tolist())))

    @classmethod
    def check(cls, params: Mapping[str, Any], cfg: Mapping[str, Any], where: str) -> None:
        super().check(params, cfg, where)
        if cfg["world"]["kind"] != "kinematic" or cfg["robot"]["kind"] != "planar":
            raise ConfigError(f"{where}: wrapper {cls.name!r} needs a planar arm in the kinematic world")
        extra = finite_number(params["extra_m"], f"{where}: {cls.name}.extra_m", -MAX_EXTRA_M, MAX_EXTRA_M)
        if cfg["robot"]["link_lengths_m"][-1] + extra <= 0.0:
            raise ConfigError(f"{where}: {cls.name}.extra_m = {extra:g} leaves the last link no length")
