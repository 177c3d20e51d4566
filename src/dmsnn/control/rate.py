"""A servo loop on the wall clock: fixed-rate ticks, each step's deadline, what a missed one does (docs/rate.md).

With ``servo.rate_hz`` > 0 step k is due at tick t0 + k T (T = 1 / rate_hz, on ``time.perf_counter``); its command
must be ready before the next tick, its deadline. The loop sleeps to each tick (never busy-waits). A step whose
command is ready after its deadline is a miss: the command is dropped and the arm is stopped (zero velocity), as
the visual servo loop stops it on a lost marker, because that command was computed from what the sensors said a
period or more ago; the next step starts at the first tick still ahead (missed ticks are not made up). More than
``servo.max_miss_fraction`` of the last ``servo.miss_window`` steps missed stops the trial with a reason. With
``rate_hz`` = 0 (the default) the loop runs as fast as it computes, as before; compute times are recorded alike.
In simulation the simulator's own work (rendering a frame, stepping the physics) is left out of the clock
(:meth:`LoopClock.paused`): a real camera and arm do it on their own hardware.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..settings import Servo, section


@dataclass(frozen=True)
class RateSettings:
    """``rate_hz`` (0: free-running), and the miss limit: more than ``max_miss_fraction`` of the last
    ``miss_window`` steps missed stops a trial."""

    rate_hz: float = 0.0
    max_miss_fraction: float = 0.2
    miss_window: int = 50

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> RateSettings:
        s: Servo = section(cfg, "servo")
        return cls(s.rate_hz, s.max_miss_fraction, s.miss_window)

    @property
    def on_clock(self) -> bool:
        """Whether the loop runs at a fixed rate on the wall clock."""
        return self.rate_hz > 0.0


def loop_period_s(cfg: Mapping[str, Any]) -> float:
    """The servo loop's period (s): 1 / ``servo.rate_hz`` on the wall clock, else ``control.period_ms``. The time
    one step stands for in simulation, and what converts a sensor delay in ms to steps."""
    rate = section(cfg, "servo").rate_hz
    return 1.0 / rate if rate > 0.0 else section(cfg, "control").period_s


@dataclass
class StepTimes:
    """One trial's loop record: per step, the compute time (s: from the step's start to its command being ready)
    and whether it missed its deadline; ``wall_s`` from the first step's start to the last one's end (its deadline,
    when it was on time on the clock); ``stop_reason``
    why the clock stopped the trial ("" if it did not)."""

    compute_s: list[float] = field(default_factory=list)
    missed: list[bool] = field(default_factory=list)
    wall_s: float = 0.0
    stop_reason: str = ""


class LoopClock:
    """The ticks of one trial. Per step: :meth:`begin` when the step starts, :meth:`ready` when its command is
    ready (False: missed, send zero instead), :meth:`sleep_to_tick` (or :meth:`until_tick` for an arm whose own
    wait is wall time) before the next. ``clock`` and ``sleep`` are injectable (tests)."""

    def __init__(
        self,
        settings: RateSettings,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.settings = settings
        self.period_s = 1.0 / settings.rate_hz if settings.on_clock else 0.0
        self._clock, self._sleep = clock, sleep
        self.times = StepTimes()
        self._t0: float | None = None
        self._tick = 0.0  # the current step's tick (its scheduled start)
        self._started = 0.0  # when the current step began
        self._window: deque[bool] = deque(maxlen=settings.miss_window)

    @property
    def stop_reason(self) -> str:
        return self.times.stop_reason

    def begin(self) -> None:
        """The step starts (the first one sets the loop's start, t0)."""
        now = self._clock()
        if self._t0 is None:
            self._t0 = self._tick = now
        self._started = now

    def ready(self) -> bool:
        """The step's command is ready: records its compute time; True when it met its deadline (always, when
        free-running). A miss past the limit sets :attr:`stop_reason`."""
        now = self._clock()
        late = self.settings.on_clock and now > self._tick + self.period_s
        self.times.compute_s.append(now - self._started)
        self.times.missed.append(late)
        end = max(now, self._tick + self.period_s)  # an on-time step lasts to its deadline (free-running: now)
        self.times.wall_s = end - (self._t0 if self._t0 is not None else now)
        self._window.append(late)
        s = self.settings
        misses = sum(self._window)
        if late and misses > s.max_miss_fraction * s.miss_window:
            self.times.stop_reason = (
                f"deadline: {misses} of the last {len(self._window)} steps missed the {1e3 * self.period_s:.3g} ms "
                f"period of {s.rate_hz:g} Hz, more than servo.max_miss_fraction = {s.max_miss_fraction:g} of "
                f"servo.miss_window = {s.miss_window}; the arm was stopped"
            )
        return not late

    def until_tick(self) -> float:
        """Seconds from now to the next tick still ahead, which becomes the next step's (0 when free-running)."""
        if not self.settings.on_clock:
            return 0.0
        now = self._clock()
        ahead = max(1, math.ceil((now - self._tick) / self.period_s))  # a missed step's next tick is the first ahead
        self._tick += ahead * self.period_s
        return max(0.0, self._tick - now)

    @contextmanager
    def paused(self) -> Iterator[None]:
        """Time spent inside does not count: the clock's schedule moves on by it. For a simulator's own work (a
        frame rendered, physics stepped), which a real camera and arm do on their own hardware."""
        start = self._clock()
        try:
            yield
        finally:
            if self._t0 is not None:
                spent = self._clock() - start
                self._t0, self._tick, self._started = self._t0 + spent, self._tick + spent, self._started + spent

    def sleep_to_tick(self) -> None:
        """Sleep (not spin) until the next tick; nothing when free-running."""
        left = self.until_tick()
        if left > 0.0:
            self._sleep(left)


def loop_summary(records: Sequence[StepTimes], rate_hz: float) -> dict[str, Any]:
    """The JSON's loop figures over every trial: per-step compute time p50, p99, max (ms), missed deadlines (count,
    fraction of steps), the achieved rate (steps per second of loop wall time), the trials the clock stopped and
    why."""
    compute = np.concatenate([np.asarray(r.compute_s, float) for r in records]) if records else np.zeros(0)
    missed = sum(sum(r.missed) for r in records)
    steps = int(compute.size)
    wall = sum(r.wall_s for r in records)
    reasons = [r.stop_reason for r in records if r.stop_reason]

    def ms(q: float) -> float:
        return 1e3 * float(np.percentile(compute, q)) if steps else float("nan")

    return {
        "rate_hz": rate_hz,
        "steps": steps,
        "compute_ms_p50": ms(50),
        "compute_ms_p99": ms(99),
        "compute_ms_max": 1e3 * float(compute.max()) if steps else float("nan"),
        "missed_deadlines": int(missed),
        "missed_fraction": missed / steps if steps else float("nan"),
        "achieved_rate_hz": steps / wall if wall > 0 else float("nan"),
        "deadline_stops": len(reasons),
        "stop_reasons": sorted(set(reasons)),
    }
