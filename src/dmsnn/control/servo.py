"""Closed-loop servoing toward task-space targets and the paper's servo metrics.

Loop (every control period T): e = x_d - x, v_d = kappa_x e / ||e|| with the gain
schedule kappa_x = min(max_speed, gain * ||e||) (constant speed far away, exponential
approach near the target), plus, with ``servo.path_gain_per_s`` > 0 (not in the paper), a pull back to the
straight line from the start (:func:`~.gain_schedule.line_pull`), and, with ``servo.integral_gain_per_s`` > 0,
the integral of what the sensed velocity fell short of v_d (:class:`~.gain_schedule.ShortfallIntegral`); both
"auto" by default: on for an arm with more joints than task dimensions, off (the paper's loop) for the others
(:meth:`ServoSettings.loop_gains`), theta_dot = controller(q, v_d), q += theta_dot T, a joint that
would pass its range stopping at the limit (:mod:`.joint_limits`; in a period with a joint held,
``servo.limit_escape = "resolve"`` re-solves the others, :mod:`.limit_slide`). With ``servo.joint_ranges = "free"``
(the paper's test) joints pass their ranges. A trial succeeds when ||e|| < success_mm with every joint in its
range (held) or on the error alone (free); it stops then, or after max_steps periods. With
``servo.rate_hz`` the loop keeps the wall clock's ticks (:mod:`.rate`: a late command is dropped and the arm held
still, too many late ones stop the trial), and with ``servo.sensor_delay_ms`` the controller senses x late
(:mod:`dmsnn.sensing.latency`); the metrics are always the true positions'.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import auto_loop_gains
from ..errors import SensorError, WorkspaceError
from ..params import default_of
from ..robots import Kinematics, joint_numbers
from ..sensing.latency import DelayLine
from ..settings import Control, Servo, section
from .activity import Activity, activity_summary
from .controllers import Controller
from .gain_schedule import ShortfallIntegral, approach_velocity, line_pull
from .joint_limits import clip_to_ranges, outside_ranges, require_in_ranges
from .limit_slide import LimitSlide
from .metrics import algorithm2_max_deviation, direction_error_deg, e_mean_sigma, straight_reference, xi
from .observer import KinematicStep, ServoObserver
from .online_learning import Learner
from .rate import LoopClock, RateSettings, StepTimes, loop_period_s, loop_summary


@dataclass
class Trial:
    """One servo run: positions visited (m), desired and achieved task velocities (m/s).

    ``clipped``: per period, whether a joint was stopped at its range (the command would have taken it past);
    ``ended_outside``: with held joints, a joint ended outside its range (cannot happen: starts outside are refused
    and commands are clipped; checked anyway, and such a trial is no success); with free joints, always False;
    ``activity``: a spiking controller's spikes and synaptic events in the trial (None for the others); ``loop``:
    each step's compute time and deadline, and why the clock stopped the trial, if it did (:mod:`.rate`)."""

    target_index: int
    start_q: np.ndarray
    target_x: np.ndarray
    path: np.ndarray
    v_desired: np.ndarray
    v_achieved: np.ndarray
    success: bool
    final_error_m: float
    steps: int
    clipped: np.ndarray  # (steps,) bool
    ended_outside: bool = False
    activity: Activity | None = None
    loop: StepTimes = field(default_factory=StepTimes)

    @property
    def clipped_steps(self) -> int:
        """Periods in which a joint was stopped at its range."""
        return int(np.count_nonzero(self.clipped))

    @property
    def touched_limit(self) -> bool:
        """Whether a joint reached and pressed against its range during the trial."""
        return self.clipped_steps > 0

    @property
    def max_deviation_m(self) -> float:
        """Algorithm 2: the largest distance of the path from the straight segment x_i → x_d."""
        return algorithm2_max_deviation(self.path, straight_reference(self.path[0], self.target_x))


@dataclass(frozen=True)
class ServoSettings:
    """The planar servo protocol in SI units; the defaults are the declared settings' (:mod:`dmsnn.settings`).
    ``period_s``: the loop's (:func:`~.rate.loop_period_s`)."""

    period_s: float = 1e-3 * default_of(Control, "period_ms")
    max_steps: int = default_of(Servo, "max_steps")
    success_m: float = default_of(Servo, "success_mm") / 1e3
    max_speed_m_s: float = default_of(Servo, "max_speed_m_s")
    gain_per_s: float = default_of(Servo, "gain_per_s")
    path_gain_per_s: float | str = default_of(Servo, "path_gain_per_s")
    integral_gain_per_s: float | str = default_of(Servo, "integral_gain_per_s")
    rate: RateSettings = RateSettings()
    joint_ranges: str = default_of(Servo, "joint_ranges")
    limit_escape: str = default_of(Servo, "limit_escape")

    def loop_gains(self, robot: Kinematics) -> tuple[float, float]:
        """(path gain, integral gain) in 1/s for ``robot``, "auto" resolved by :func:`~dmsnn.config.auto_loop_gains`."""
        auto = auto_loop_gains(robot.n_joints, robot.task_dim)
        given = (self.path_gain_per_s, self.integral_gain_per_s)
        return tuple(a if g == "auto" else float(g) for g, a in zip(given, auto))  # type: ignore[return-value]

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> ServoSettings:
        s: Servo = section(cfg, "servo")
        return cls(
            loop_period_s(cfg),
            s.max_steps,
            s.success_mm / 1e3,
            s.max_speed_m_s,
            s.gain_per_s,
            s.path_gain_per_s,
            s.integral_gain_per_s,
            RateSettings.from_config(cfg),
            s.joint_ranges,
            s.limit_escape,
        )


def check_target(robot: Kinematics, x_target: np.ndarray) -> np.ndarray:
    """Reject NaN/inf targets and targets outside the arm's reach (WorkspaceError names the bound).

    The reach check (``robot.workspace_reach_m``, where the robot has one) measures the target's distance from
    the arm's base, the origin of the robot frame; a target within it may still be out of reach of the joint
    ranges, which the servo loop then holds (:mod:`.joint_limits`)."""
    x = np.asarray(x_target, dtype=float)
    if x.shape != (robot.task_dim,) or not np.all(np.isfinite(x)):
        raise SensorError(f"target must be {robot.task_dim} finite numbers (m), got {x_target!r}")
    reach = getattr(robot, "workspace_reach_m", None)
    if reach is not None and np.linalg.norm(x) > reach:
        raise WorkspaceError(f"target {x.tolist()} is {np.linalg.norm(x):.4f} m from the base; reach is {reach:.4f} m")
    return x


def servo_trial(
    robot: Kinematics,
    controller: Controller,
    q_start: np.ndarray,
    x_target: np.ndarray,
    settings: ServoSettings,
    target_index: int = 0,
    observer: ServoObserver | None = None,
    sensor: DelayLine | None = None,
) -> Trial:
    """Drive from ``q_start`` toward ``x_target`` with ``controller``; never runs past ``max_steps``.

    Each command is clipped at the joint ranges (:func:`~.joint_limits.clip_to_ranges`): the achieved task
    velocity is that of the applied command, and the trial counts the clipped periods. A ``q_start`` outside the
    ranges is refused (WorkspaceError naming the joint, its angle and its range in degrees). A
    :class:`~.online_learning.Learner` observes (q, x) at the start of every period; an ``observer``
    (:class:`~.observer.ServoObserver`) is shown every period (:class:`~.observer.KinematicStep`, the true position)
    and the trial. ``sensor``: x as the controller senses it, late (reset here); the joint angles (encoders) are not
    delayed. On the clock of ``settings.rate``, a step whose command comes after its deadline applies zero instead
    (:mod:`.rate`)."""
    x_target = check_target(robot, x_target)
    q = np.array(q_start, dtype=float)
    ranges = robot.joint_ranges_rad
    numbers = joint_numbers(robot)
    require_in_ranges(q, ranges, "servo start posture", numbers)
    controller.reset(q)
    if observer is not None:
        observer.trial_started(controller, target_index)
    learner = controller if isinstance(controller, Learner) else None
    path, vds, vas, clipped = [robot.fk(q)], [], [], []
    sensed: list[np.ndarray] = []  # x as the controller sensed it, per period
    if sensor is not None:
        sensor.reset()
    path_gain, integral_gain = settings.loop_gains(robot)
    shortfall = ShortfallIntegral(integral_gain, settings.max_speed_m_s, robot.task_dim)
    clock = LoopClock(settings.rate)
    held = settings.joint_ranges == "held"
    slide = LimitSlide(robot.n_joints, robot.task_dim) if held and settings.limit_escape == "resolve" else None
    steps = 0
    for steps in range(1, settings.max_steps + 1):
        clock.begin()
        x = path[-1] if sensor is None else sensor.push(path[-1])
        sensed.append(x)
        if learner is not None:
            learner.observe(q, x, (steps - 1) * settings.period_s)
        e = x_target - x
        dist = float(np.linalg.norm(e))
        if dist < settings.success_m:
            steps -= 1
            break
        v_d = approach_velocity(e, settings.max_speed_m_s, settings.gain_per_s)
        if path_gain > 0.0:
            v_d = v_d + line_pull(x, sensed[0], x_target, path_gain)
        if integral_gain > 0.0:
            if len(sensed) > 1:
                shortfall.add(vds[-1], (sensed[-1] - sensed[-2]) / settings.period_s, settings.period_s)
            v_d = v_d + shortfall.correction
        qdot = controller.command(q, v_d)
        if not np.all(np.isfinite(qdot)):
            raise SensorError(f"controller {controller.name} returned a non-finite joint velocity {qdot.tolist()}")
        commanded = qdot
        if not clock.ready():  # late: computed from what was sensed a period ago or more; hold the arm still
            qdot = np.zeros_like(qdot)
        if held:
            q_next, applied, hit = clip_to_ranges(q, qdot, settings.period_s, ranges)
            if slide is not None and hit.any():  # the period still counts as held (``hit``)
                q_next, applied, _ = clip_to_ranges(q, slide.command(applied, v_d, hit), settings.period_s, ranges)
        else:
            q_next, applied, hit = q + qdot * settings.period_s, qdot, np.zeros(len(q), dtype=bool)
        if observer is not None:
            time_s = (steps - 1) * settings.period_s
            at = {"position_m": path[-1], "target_m": x_target}
            observer.step(KinematicStep(steps - 1, time_s, q, v_d, commanded, applied, **at))
        qdot = applied
        clipped.append(bool(hit.any()))
        vds.append(v_d)
        vas.append(robot.jacobian(q) @ qdot)
        path.append(robot.fk(q_next))
        if slide is not None:
            slide.observe(q_next - q, path[-1] - path[-2])
        q = q_next
        if clock.stop_reason:
            break
        clock.sleep_to_tick()
    final = float(np.linalg.norm(x_target - path[-1]))
    outside = held and bool(outside_ranges(q, ranges, numbers))
    dim = robot.task_dim
    activity = getattr(controller, "activity", None)
    stopped = bool(clock.stop_reason)
    trial = Trial(
        target_index,
        np.array(q_start, dtype=float),
        x_target,
        np.array(path),
        np.array(vds).reshape(-1, dim),
        np.array(vas).reshape(-1, dim),
        final < settings.success_m and not outside and not stopped,
        final,
        steps,
        np.array(clipped, dtype=bool),
        outside,
        activity=activity.snapshot() if isinstance(activity, Activity) else None,
        loop=clock.times,
    )
    if observer is not None:
        at_end = {"position_m": path[-1], "target_m": x_target}
        observer.step(KinematicStep(steps, steps * settings.period_s, q, None, None, None, **at_end))
        observer.trial_ended(trial)
    return trial


def trial_pairs(robot: Kinematics, n_targets: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seeded (start joints, target position) pairs, both drawn uniformly in the joint ranges (so reachable)."""
    rng = np.random.default_rng(seed)
    starts = robot.sample_joints(rng, n_targets)
    goals = robot.sample_joints(rng, n_targets)
    return [(s, robot.fk(g)) for s, g in zip(starts, goals)]


@dataclass
class ServoReport:
    """Aggregate metrics of a servo protocol (the JSON contract of ``dmsnn servo``)."""

    controller: str
    trials: list[Trial] = field(repr=False)
    rate_hz: float = 0.0

    def summary(self) -> dict[str, Any]:
        """success_rate, e_mean/sigma over successful trials (Algorithm 2), xi, direction error, ...,
        ``clipped_trial_fraction`` (trials in which a joint was stopped at its range), ``loop``: the steps' compute
        times, missed deadlines and achieved rate (:func:`~.rate.loop_summary`), and for a spiking controller
        ``activity`` (:func:`~.activity.activity_summary`: spikes and synaptic events per control period and reach).

        xi and the direction error are over the periods in which no joint was held at its range: there the limit,
        not the controller, sets the direction (``clipped_period_fraction`` says how many periods were left out).
        """
        ok = [t for t in self.trials if t.success]
        e_mean, sigma = e_mean_sigma([t.max_deviation_m for t in ok])
        free = np.concatenate([~t.clipped for t in self.trials]) if self.trials else np.zeros(0, dtype=bool)
        vd = np.concatenate([t.v_desired for t in self.trials])[free]
        va = np.concatenate([t.v_achieved for t in self.trials])[free]
        ang = direction_error_deg(vd, va)
        per_target: dict[int, list[float]] = {}
        for t in ok:
            per_target.setdefault(t.target_index, []).append(t.max_deviation_m)
        reaches = [t.activity for t in self.trials if t.activity is not None]
        activity = {"activity": activity_summary(reaches)} if reaches else {}
        return {
            "controller": self.controller,
            "n_trials": len(self.trials),
            "n_targets": len({t.target_index for t in self.trials}),  # distinct: repeats of a reset network are copies
            "n_success": len(ok),
            "success_rate": len(ok) / len(self.trials) if self.trials else float("nan"),
            "e_mean_mm": 1e3 * e_mean,
            "sigma_servoing_mm": 1e3 * sigma,
            "xi": xi(vd, va) if len(vd) else float("nan"),
            "direction_error_deg": float(np.nanmean(ang)) if len(ang) and not np.all(np.isnan(ang)) else float("nan"),
            "median_steps": float(np.median([t.steps for t in self.trials])) if self.trials else float("nan"),
            "clipped_trial_fraction": (
                sum(t.touched_limit for t in self.trials) / len(self.trials) if self.trials else float("nan")
            ),
            "clipped_period_fraction": float(1.0 - free.mean()) if len(free) else float("nan"),
            "final_error_mm": [1e3 * t.final_error_m for t in self.trials],
            "per_target": {
                str(k): {
                    "e_mean_mm": 1e3 * float(np.mean(v)),
                    "sigma_mm": 1e3 * float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
                    "n": len(v),
                }
                for k, v in sorted(per_target.items())
            },
            **activity,
            "loop": loop_summary([t.loop for t in self.trials], self.rate_hz),
        }
