"""Visual servoing in sensor space through the :class:`RobotArm` and :class:`Camera` interfaces.

Every control period: capture, track the marker, filter its camera-frame position (the
paper's first-order filter), form the error to the target — given in the image (pixels)
and, for spatial tasks, in depth — as a metric camera-frame vector (the target pixel is
back-projected at the current depth for planar tasks, at the target depth for spatial
ones), v_d = kappa_x e/||e|| with kappa_x = min(max_speed, gain ||e||), command the
controller's joint velocities, wait one period. Given the joint ranges, each command is
clipped at them first (:mod:`.joint_limits`): a joint the command would take past its range
is sent the velocity that stops it at the limit, one already beyond it only moves back in.
Success: the raw measurement within ``success_px`` of the target in each image coordinate
(and ``success_depth_m`` in depth), with every joint in its range (within
:data:`RANGE_TOLERANCE_DEG`). A period without a usable marker stops the arm: the marker lost, a
frame the camera or the tracker refuses (:class:`~dmsnn.errors.SensorError`: stale, impossible, none
in time), or a marker that moved farther since it was last seen than the arm can carry it
(:data:`MAX_MARKER_SPEED_M_S`); ``max_lost_frames`` such periods in a row end the trial, flagged lost
with the last reason. Any other exception stops the arm before it propagates.
With ``servo.rate_hz`` the loop keeps the wall clock's ticks (:mod:`.rate`): a step whose command is late stops
the arm instead (as a lost marker does), too many late ones end the trial, and a frame whose timestamp is not
newer than the last one used (a camera slower than the loop) is refused like a stale one, never used twice.
This module imports no simulator: a real UR3 driver and a D415 plug in unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import SensorError
from ..params import default_of
from ..sensing import Camera, FirstOrderFilter, Frame, MarkerTracker, Observation, RobotArm
from ..settings import Control, Vision, VisualServo, section
from .controllers import Controller
from .gain_schedule import approach_velocity
from .joint_limits import clip_to_ranges, outside_ranges
from .observer import CameraStep, ServoObserver
from .online_learning import Learner
from .rate import LoopClock, RateSettings, StepTimes, loop_period_s, loop_summary

RANGE_TOLERANCE_DEG = 0.5  # a real or simulated velocity servo may carry a joint this far past where it was stopped
MAX_MARKER_SPEED_M_S = 1.0  # a UR3's tool speed limit: the marker cannot move faster between two frames (or
# twice the commanded max_speed_m_s, where that is faster)
MARKER_JUMP_SLACK_M = 0.05  # plus this (tracking noise, depth holes at the blob's edge)


@dataclass(frozen=True)
class VisualServoSettings:
    """The visual-servo protocol in SI units; the defaults are the declared settings' (:mod:`dmsnn.settings`).
    ``period_s``: the loop's (:func:`~.rate.loop_period_s`)."""

    period_s: float = default_of(Control, "period_ms") / 1e3
    max_time_s: float = default_of(VisualServo, "max_time_s")
    success_px: float = default_of(VisualServo, "success_px")
    success_depth_m: float = default_of(VisualServo, "success_depth_mm") / 1e3
    max_speed_m_s: float = default_of(VisualServo, "max_speed_m_s")
    gain_per_s: float = default_of(VisualServo, "gain_per_s")
    spatial: bool = default_of(VisualServo, "task") == "spatial"
    filter_lambda: float = default_of(Vision, "filter_lambda")
    max_lost_frames: int = 5  # frames in a row without the marker before the trial is called failed
    rate: RateSettings = RateSettings()

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> VisualServoSettings:
        vs: VisualServo = section(cfg, "visual_servo")
        return cls(
            loop_period_s(cfg),
            vs.max_time_s,
            vs.success_px,
            vs.success_depth_mm / 1e3,
            vs.max_speed_m_s,
            vs.gain_per_s,
            vs.task == "spatial",
            section(cfg, "vision").filter_lambda,
            rate=RateSettings.from_config(cfg),
        )

    @property
    def dims(self) -> int:
        """Task dimensions: image x1, x2 (planar) or x1, x2, x3 (spatial)."""
        return 3 if self.spatial else 2


@dataclass
class VisualTrial:
    """One visual servo run: per-period image error (px), depth error (m), and the outcome.

    ``clipped_steps``: the periods whose command was clipped at the joint ranges; ``started_outside`` /
    ``ended_outside``: a joint read more than :data:`RANGE_TOLERANCE_DEG` outside its range at the start / the
    end (such a trial is no success). All three stay 0 / False when the loop was given no ranges.
    ``lost_reason``: why the last period without a usable marker had none (the SensorError's message); ``loop``:
    each step's compute time and deadline, and why the clock stopped the trial, if it did (:mod:`.rate`)."""

    times_s: np.ndarray
    pixel_error: np.ndarray
    depth_error_m: np.ndarray
    success: bool
    lost: bool
    time_to_reach_s: float
    target_px: tuple[float, float]
    frames: list[np.ndarray] = field(default_factory=list, repr=False)
    clipped_steps: int = 0
    started_outside: bool = False
    ended_outside: bool = False
    lost_reason: str = ""
    loop: StepTimes = field(default_factory=StepTimes)

    @property
    def final_error_px(self) -> float:
        return float(np.abs(self.pixel_error[-1]).max()) if len(self.pixel_error) else float("nan")

    @property
    def final_error_depth_mm(self) -> float:
        return 1e3 * float(abs(self.depth_error_m[-1])) if len(self.depth_error_m) else float("nan")


def reached(obs: Observation, target: Observation, s: VisualServoSettings) -> bool:
    ok = abs(obs.u - target.u) < s.success_px and abs(obs.v - target.v) < s.success_px
    return ok and (not s.spatial or abs(obs.depth_m - target.depth_m) < s.success_depth_m)


def visual_servo_trial(
    arm: RobotArm,
    camera: Camera,
    tracker: MarkerTracker,
    controller: Controller,
    target: Observation,
    settings: VisualServoSettings,
    gif_stride: int = 0,
    joint_ranges_rad: np.ndarray | None = None,
    observer: ServoObserver | None = None,
    index: int = 0,
    realtime_arm: bool = False,
) -> VisualTrial:
    """Servo the marker to ``target``.

    ``arm`` exposes the controlled joints only (``URArm``, the simulated camera world; a whole arm is wrapped in
    :class:`~dmsnn.sensing.ArmSubset`). ``joint_ranges_rad``: the
    controlled joints' ``[lo, hi]`` (rad); each command is clipped at them for one period
    (:func:`~.joint_limits.clip_to_ranges`) before it is sent. A start outside them is not refused (the arm
    stands where it stands: a stop's overshoot, an encoder a hair past a limit) but recorded, and a trial
    that ends outside is no success. None: commands go out unclipped. A
    :class:`~.online_learning.Learner` observes the joints and the marker's camera-frame position at
    every frame the marker is seen. An ``observer`` (:class:`~.observer.ServoObserver`) is shown every period the
    marker is seen (:class:`~.observer.CameraStep`) and the trial, ``index`` the protocol's task index.
    ``realtime_arm``: the arm's ``wait`` is wall time (a real arm: on the clock it waits out each tick), else the
    arm's own time (a simulator: it advances one period, then the loop sleeps to the tick; its rendering and physics
    are left out of the clock and of the compute times).
    """
    filt = FirstOrderFilter(settings.filter_lambda)
    dims = settings.dims
    q_start = arm.read_joints()
    controller.reset(q_start)
    if observer is not None:
        observer.trial_started(controller, index)
    learner = controller if isinstance(controller, Learner) else None
    tol = np.deg2rad(RANGE_TOLERANCE_DEG)
    ranges = None if joint_ranges_rad is None else np.asarray(joint_ranges_rad, dtype=float)
    started_outside = ranges is not None and bool(outside_ranges(q_start, ranges, tolerance_rad=tol))
    times, pix, dep, frames = [], [], [], []
    lost_run, success, lost, clipped, reason = 0, False, False, 0, ""
    seen: tuple[np.ndarray, int] | None = None  # the last accepted marker position (m) and its period
    q = q_start  # the joints as last read
    n_periods = int(round(settings.max_time_s / settings.period_s))
    clock = LoopClock(settings.rate)
    last_frame_s: float | None = None  # the timestamp of the last frame a step used, on the clock

    def next_tick() -> None:
        if realtime_arm and settings.rate.on_clock:
            arm.wait(clock.until_tick())
        else:
            with clock.paused():  # a simulator steps its physics: not the loop's time
                arm.wait(settings.period_s)
            clock.sleep_to_tick()

    def capture() -> Frame:
        if realtime_arm:
            return camera.capture()
        with clock.paused():  # a simulated camera renders: not the loop's time
            return camera.capture()

    try:
        for k in range(n_periods + 1):
            clock.begin()
            try:
                frame = capture()
                if last_frame_s is not None and not frame.time_s > last_frame_s:
                    raise SensorError(
                        f"the frame taken at {frame.time_s:.4f} s is no newer than the one the last step used "
                        f"({last_frame_s:.4f} s): the camera delivers slower than servo.rate_hz = "
                        f"{settings.rate.rate_hz:g} Hz"
                    )
                if settings.rate.on_clock:
                    last_frame_s = frame.time_s
                obs = tracker.detect(frame)
                if seen is not None:
                    fastest = max(MAX_MARKER_SPEED_M_S, 2 * settings.max_speed_m_s)
                    _check_jump(seen[0], obs.position_m, (k - seen[1]) * settings.period_s, fastest)
                lost_run, seen = 0, (obs.position_m, k)
            except SensorError as exc:  # a lost marker, a stale or impossible frame, no frame in time: hold still
                lost_run, reason = lost_run + 1, str(exc)
                arm.stop()
                clock.ready()
                if lost_run >= settings.max_lost_frames:
                    lost = True
                    break
                if clock.stop_reason:
                    break
                next_tick()
                continue
            if gif_stride and k % gif_stride == 0:
                frames.append(frame.rgb)
            times.append(k * settings.period_s)
            pix.append((obs.u - target.u, obs.v - target.v))
            dep.append(obs.depth_m - target.depth_m)
            success = reached(obs, target, settings)
            if success or k == n_periods:
                if observer is not None:
                    observer.step(_seen(k, settings, q, None, None, None, frame.rgb, obs, target))
                break
            s_f = filt(obs.position_m)
            z_goal = target.depth_m if settings.spatial else s_f[2]
            goal = frame.intrinsics.back_project(target.u, target.v, z_goal)
            v_d = approach_velocity((goal - s_f)[:dims], settings.max_speed_m_s, settings.gain_per_s)
            q = arm.read_joints()
            if learner is not None:
                learner.observe(q, obs.position_m[:dims], k * settings.period_s)
            qdot = controller.command(q, v_d)
            sent = qdot
            if ranges is not None:
                _, sent, hit = clip_to_ranges(q, qdot, settings.period_s, ranges)
                clipped += bool(hit.any())
            if clock.ready():
                arm.send_velocity(sent)
            else:  # late: computed from a frame a period old or more; hold the arm still, as on a lost marker
                arm.stop()
                sent = np.zeros_like(sent)
            if observer is not None:  # after the command: its time delays the next reading, not this command
                observer.step(_seen(k, settings, q, v_d, qdot, sent, frame.rgb, obs, target))
            if clock.stop_reason:
                break
            next_tick()
    except BaseException:
        arm.stop()
        raise
    arm.stop()
    ended_outside = ranges is not None and bool(outside_ranges(arm.read_joints(), ranges, tolerance_rad=tol))
    success = success and not ended_outside and not clock.stop_reason
    t_reach = times[-1] if success else float("nan")
    trial = VisualTrial(
        np.array(times),
        np.array(pix).reshape(-1, 2),
        np.array(dep),
        success,
        lost,
        t_reach,
        (target.u, target.v),
        frames,
        clipped,
        started_outside,
        ended_outside,
        reason if lost else "",
        clock.times,
    )
    if observer is not None:
        observer.trial_ended(trial)
    return trial


def _seen(
    k: int,
    settings: VisualServoSettings,
    q: np.ndarray,
    v_d: np.ndarray | None,
    commanded: np.ndarray | None,
    applied: np.ndarray | None,
    rgb: np.ndarray,
    obs: Observation,
    target: Observation,
) -> CameraStep:
    """The observer's record of period ``k``, in which the marker was seen at ``obs``."""
    return CameraStep(
        k,
        k * settings.period_s,
        q,
        v_d,
        commanded,
        applied,
        rgb=rgb,
        marker_px=(obs.u, obs.v),
        marker_m=obs.position_m,
        target_px=(target.u, target.v),
        depth_error_m=obs.depth_m - target.depth_m,
    )


def _check_jump(before_m: np.ndarray, now_m: np.ndarray, elapsed_s: float, fastest_m_s: float) -> None:
    """SensorError if the marker moved farther than the arm can carry it at ``fastest_m_s`` in ``elapsed_s``
    (another green object, a depth outlier)."""
    dist = float(np.linalg.norm(now_m - before_m))
    reach = fastest_m_s * elapsed_s + MARKER_JUMP_SLACK_M
    if dist > reach:
        raise SensorError(
            f"the marker jumped {dist:.3f} m in {elapsed_s:.3f} s, more than the arm carries it "
            f"({fastest_m_s:g} m/s + {MARKER_JUMP_SLACK_M:g} m = {reach:.3f} m); the observation is implausible"
        )


def summarize(trials: list[VisualTrial], spatial: bool, rate_hz: float = 0.0) -> dict[str, Any]:
    """The JSON contract of ``reproduce ur3-*``: success rate, median time to reach, final errors, the
    trials that touched a joint limit (``clipped_trial_fraction``) or ended outside the ranges, and the loop's
    figures (:func:`~.rate.loop_summary`; ``rate_hz``: the clock's)."""
    ok = [t for t in trials if t.success]
    out = {
        "success_rate": len(ok) / len(trials) if trials else float("nan"),
        "n_targets": len(trials),
        "n_lost": sum(t.lost for t in trials),
        "clipped_trial_fraction": sum(t.clipped_steps > 0 for t in trials) / len(trials) if trials else float("nan"),
        "n_ended_outside": sum(t.ended_outside for t in trials),
        "median_time_to_reach_s": float(np.median([t.time_to_reach_s for t in ok])) if ok else float("nan"),
        "final_error_px": [t.final_error_px for t in trials],
    }
    if spatial:
        out["final_error_depth_mm"] = [t.final_error_depth_mm for t in trials]
    out["loop"] = loop_summary([t.loop for t in trials], rate_hz)
    return out
