"""Sensor latency: what the controller senses arrives late, by a fixed or jittered delay (ms, seeded).

A delay needs a time base: one sample is taken every loop period (``period_s``: in simulation the control period,
``servo.rate_hz``'s on the wall clock), and a delay of d ms is ``ceil(d / period)`` periods: the controller gets
the newest sample old enough to have arrived (33 ms at a 20 ms period: the sample of 2 periods ago, 40 ms old).
A jittered delay is drawn per sample, uniformly within +-``jitter_ms`` of ``delay_ms`` (never below 0), and
samples arrive in order: never one older than the last delivered. Before a trial's first sample is that old, the
first sample is delivered (the arm stood at its start before the trial began).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from ..errors import ConfigError
from .camera import Camera, Frame

T = TypeVar("T")
MAX_DELAY_MS = 10_000.0  # as servo.sensor_delay_ms


@dataclass(frozen=True)
class Latency:
    """A sensor's delay (ms), its jitter (ms, +-) and the jitter's seed; all zero: no latency."""

    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("delay_ms", "jitter_ms"):
            value = getattr(self, name)
            ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
            if not ok or not 0.0 <= value <= MAX_DELAY_MS:
                raise ConfigError(
                    f"sensor latency {name} must be a finite number in [0, {MAX_DELAY_MS:g}] ms, got {value!r}"
                )

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> Latency:
        s = cfg["servo"]
        return cls(float(s["sensor_delay_ms"]), float(s["sensor_jitter_ms"]), int(s["sensor_delay_seed"]))

    @property
    def any(self) -> bool:
        return self.delay_ms > 0.0 or self.jitter_ms > 0.0

    def line(self, period_s: float) -> DelayLine | None:
        """The delay line of this latency at one sample per ``period_s``; None when there is no latency."""
        return DelayLine(self, period_s) if self.any else None


def delay_steps(delay_ms: float, period_s: float) -> int:
    """Periods of ``period_s`` (s) that make a delay of ``delay_ms``: the least whole number of periods at least
    that long (a delay of exactly n periods is n)."""
    return max(0, math.ceil(delay_ms / (1e3 * period_s) - 1e-9))


class DelayLine(Generic[T]):
    """Push the sample taken now, get the one the controller sees (:class:`Latency`'s rules). The jitter's draws go
    on from trial to trial; :meth:`reset` forgets the samples at a trial's start."""

    def __init__(self, latency: Latency, period_s: float) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ConfigError(f"a sensor delay needs a loop period > 0 s, got {period_s!r}")
        self.latency, self.period_s = latency, period_s
        self.max_steps = delay_steps(latency.delay_ms + latency.jitter_ms, period_s)
        self._rng = np.random.default_rng(latency.seed)
        self._samples: deque[T] = deque(maxlen=self.max_steps + 1)
        self._pushed = 0
        self._last = 0  # the index of the last sample delivered
        self.delays: list[int] = []  # each delivery's age in periods (as drawn, before the in-order rule)

    def reset(self) -> None:
        self._samples.clear()
        self._pushed, self._last = 0, 0
        self.delays.clear()

    def push(self, sample: T) -> T:
        """The sample seen now, ``sample`` being the one taken now."""
        self._samples.append(sample)
        now = self._pushed
        self._pushed += 1
        lat = self.latency
        delay_ms = lat.delay_ms
        if lat.jitter_ms > 0.0:
            delay_ms = max(0.0, delay_ms + float(self._rng.uniform(-lat.jitter_ms, lat.jitter_ms)))
        steps = delay_steps(delay_ms, self.period_s)
        self.delays.append(steps)
        index = max(self._last, now - steps, 0)
        self._last = index
        return self._samples[index - (self._pushed - len(self._samples))]


class DelayedCamera:
    """``camera`` seen through ``line``: each capture takes a frame and returns the one the delay lets through,
    with its own (older) timestamp. Attributes other than ``capture`` are the camera's (``intrinsics``, a
    simulated camera's pose)."""

    def __init__(self, camera: Camera, line: DelayLine[Frame]) -> None:
        self.camera, self.line = camera, line

    def capture(self) -> Frame:
        return self.line.push(self.camera.capture())

    def __getattr__(self, attr: str) -> Any:
        if attr in ("camera", "line"):  # not yet set: no recursion
            raise AttributeError(attr)
        return getattr(self.camera, attr)
