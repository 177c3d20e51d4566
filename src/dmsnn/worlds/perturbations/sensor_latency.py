"""What the controller senses arrives late (``sensor_latency``): a fixed or jittered delay, in ms, seeded."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from ...control.protocol import Trials
from ...errors import ConfigError
from ...params import SEED
from ...sensing.latency import MAX_DELAY_MS, Latency
from ..camera.world import CameraTrials
from ..kinematic import KinematicTrials
from .base import WorldWrapper, finite_number


class SensorLatency(WorldWrapper):
    """The task-space sensor delayed by ``delay_ms`` (ms), each sample's delay drawn within +-``jitter_ms`` of it
    (``seed``): in the kinematic world the position x, in the camera world every frame (the encoders are not
    delayed). One sample per loop period, which converts ms to periods (:mod:`dmsnn.sensing.latency`)."""

    name = "sensor_latency"
    fields = ("delay_ms", "jitter_ms", "seed")

    def __init__(self, world: Trials, delay_ms: float, jitter_ms: float = 0.0, seed: int = 0) -> None:
        inner = world.unwrapped if isinstance(world, WorldWrapper) else world
        if not isinstance(inner, KinematicTrials | CameraTrials):
            raise ConfigError(
                f"wrapper {self.name!r} delays the sensor of the kinematic or the camera world; got "
                f"{type(inner).__name__}"
            )
        self.latency = _latency({"delay_ms": delay_ms, "jitter_ms": jitter_ms, "seed": seed}, self.name)
        super().__init__(replace(inner, sensor=self.latency.line(inner.settings.period_s)))

    @classmethod
    def check(cls, params: Mapping[str, Any], cfg: Mapping[str, Any], where: str) -> None:
        super().check(params, cfg, where)
        if cfg["world"]["kind"] not in ("kinematic", "camera"):
            raise ConfigError(f"{where}: wrapper {cls.name!r} needs the kinematic or the camera world")
        _latency(params, f"{where}: {cls.name}")


def _latency(params: Mapping[str, Any], where: str) -> Latency:
    """The :class:`Latency` of a wrapper's fields; ConfigError naming ``where`` and the field's range otherwise."""
    delay = finite_number(params["delay_ms"], f"{where}.delay_ms", 0.0, MAX_DELAY_MS)
    jitter = finite_number(params["jitter_ms"], f"{where}.jitter_ms", 0.0, MAX_DELAY_MS)
    return Latency(delay, jitter, SEED(f"{where}.seed", params["seed"]))
