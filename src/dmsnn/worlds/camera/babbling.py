"""Motor babbling and commanded joint motions through :class:`RobotArm` + :class:`Camera` alone.

The arm is one of the controlled joints only (``URArm``, or :class:`~dmsnn.sensing.ArmSubset` over
the MuJoCo UR3): the same code records a dataset in simulation and on the real robot.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...control.visual_servo import VisualServoSettings
from ...errors import DmsnnError
from ...model.from_config import differential_map_layout
from ...robots import Kinematics, joint_numbers
from ...sensing import Camera, FirstOrderFilter, MarkerLost, MarkerTracker, RobotArm
from ...training.datasets import draw_postures


class MotionTimeout(DmsnnError, RuntimeError):
    """A commanded joint motion did not reach its posture in time; the arm was stopped."""


def check_arm(arm: RobotArm, robot: Kinematics) -> None:
    """ValueError unless ``arm`` exposes exactly the ``robot``'s controlled joints."""
    if arm.n_joints != robot.n_joints:
        raise ValueError(
            f"the arm exposes {arm.n_joints} joints, the task controls {robot.n_joints} "
            f"(joints {joint_numbers(robot)}): give URArm those joints, or wrap a whole arm in "
            "dmsnn.sensing.ArmSubset(arm, joints)"
        )


RANGE_SLACK_DEG = 5.0  # a joint this close outside its range (a stop's overshoot) is moved back in, not refused


def check_in_ranges(q: np.ndarray, robot: Kinematics, slack_deg: float = RANGE_SLACK_DEG) -> None:
    """DmsnnError naming each controlled joint (UR numbering, deg) more than ``slack_deg`` outside its task range:
    the arm is not in the task's configuration (e.g. a joint one turn away), and nothing should move it."""
    slack = np.deg2rad(slack_deg)
    bad = [
        f"joint {j} at {np.rad2deg(a):.1f} deg is outside [{np.rad2deg(lo):.4g}, {np.rad2deg(hi):.4g}]"
        for j, a, (lo, hi) in zip(joint_numbers(robot), np.asarray(q, float), robot.joint_ranges_rad)
        if not lo - slack <= a <= hi + slack
    ]
    if bad:
        raise DmsnnError(
            f"{'; '.join(bad)} (by more than {slack_deg:g} deg): move the arm to the task's home pose "
            "(robot.home_deg) first"
        )


@dataclass(frozen=True)
class MoveSettings:
    """A commanded motion to a posture: ``speed_rad_s`` cap on the fastest joint, a ``gain_per_s`` approach
    (speed = gain x remaining angle near the end), done within ``tolerance_rad`` on every joint, commands every
    ``period_s``, MotionTimeout after ``timeout_s``."""

    speed_rad_s: float = 0.5
    timeout_s: float = 30.0
    period_s: float = 0.02
    gain_per_s: float = 4.0
    tolerance_rad: float = 1e-3

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> MoveSettings:
        vs = cfg["visual_servo"]
        return cls(vs["move_speed_rad_s"], vs["move_timeout_s"], cfg["control"]["period_ms"] / 1e3)


def move_to(arm: RobotArm, q_target: np.ndarray, settings: MoveSettings) -> float:
    """Drive ``arm`` to ``q_target`` (rad) along the straight line in joint space; returns the time taken (s).

    Every period: the remaining angle e, the command e x min(gain, speed / max|e|), so the fastest joint
    runs at ``speed_rad_s`` until it is ``speed / gain`` rad away, then slows. The arm is stopped at the end;
    MotionTimeout (arm stopped) if it is not within ``tolerance_rad`` after ``timeout_s``.
    """
    target = np.asarray(q_target, dtype=float)
    if target.shape != (arm.n_joints,) or not np.all(np.isfinite(target)):
        raise ValueError(f"q_target must be {arm.n_joints} finite joint angles (rad); got {q_target!r}")
    elapsed = 0.0
    while True:
        err = target - arm.read_joints()
        peak = float(np.max(np.abs(err)))
        if peak <= settings.tolerance_rad:
            arm.stop()
            return elapsed
        if elapsed >= settings.timeout_s:
            arm.stop()
            raise MotionTimeout(
                f"the arm did not reach {np.rad2deg(target).round(1).tolist()} deg within {settings.timeout_s:g} s "
                f"({np.rad2deg(peak):.2f} deg left); it was stopped"
            )
        arm.send_velocity(err * min(settings.gain_per_s, settings.speed_rad_s / peak))
        arm.wait(settings.period_s)
        elapsed += settings.period_s


def record_babbling(
    cfg: Mapping[str, Any],
    arm: RobotArm,
    camera: Camera,
    robot: Kinematics,
    n: int,
    rng: np.random.Generator,
    camera_rotation: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Motor babbling from the arm's current pose: ``n`` samples at ``training.babbling.sample_rate_hz``.

    ``arm`` exposes the controlled joints only (see :func:`check_arm`) and starts inside their ranges. Linear
    joint-space moves toward random targets inside the ranges at kappa_theta drawn per target; each sample:
    encoder angles, encoder joint velocity, the camera-frame marker velocity from the filtered positions, and the
    unfiltered observation (pixel, camera-frame position). ``camera_rotation`` (a base→camera rotation,
    columns the OpenCV camera axes in the base frame) adds ``enc_xdot``, the encoder-derived camera
    velocity; without it that key is absent. The dataset format is in :mod:`.dataset`.
    """
    check_arm(arm, robot)
    check_in_ranges(arm.read_joints(), robot)
    bab = cfg["training"]["babbling"]
    dt = 1.0 / bab["sample_rate_hz"]
    dims = VisualServoSettings.from_config(cfg).dims
    tracker = MarkerTracker.from_config(cfg["vision"])
    filt = FirstOrderFilter(cfg["vision"]["filter_lambda"])
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    # targets on the limits, where the layout asks for them
    margin = differential_map_layout(cfg, robot.n_joints, dims).training_edge_margin()
    target, kappa = draw_postures(robot, rng, 1, margin)[0], rng.uniform(*bab["kappa_range_rad_s"])
    keys = ["theta", "xdot", "thetadot", "raw", "filtered", "time", "marker_px", "marker_m"]
    rows: dict[str, list] = {k: [] for k in keys + (["enc_xdot"] if camera_rotation is not None else [])}
    lost = 0
    try:  # a refused frame (SensorError) or any other exception stops the arm before it propagates
        while len(rows["theta"]) < n:
            q_now = arm.read_joints()
            err = target - q_now
            dist = float(np.linalg.norm(err))
            if dist < 1e-2:
                target, kappa = draw_postures(robot, rng, 1, margin)[0], rng.uniform(*bab["kappa_range_rad_s"])
                continue
            arm.send_velocity(kappa * err / dist if kappa * dt < dist else err / dt)
            arm.wait(dt)
            q_next = np.clip(arm.read_joints(), lo - 0.05, hi + 0.05)
            frame = camera.capture()
            try:
                obs = tracker.detect(frame)
            except MarkerLost:
                lost += 1
                filt.reset()
                continue
            prev = filt.state
            s_f = filt(obs.position_m)
            if prev is not None:
                enc = (q_next - q_now) / dt
                rows["theta"].append(q_now)
                rows["xdot"].append(((s_f - prev) / dt)[:dims])
                rows["thetadot"].append(enc)
                rows["raw"].append(obs.position_m[:dims])
                rows["filtered"].append(s_f[:dims])
                rows["time"].append(frame.time_s)
                rows["marker_px"].append((obs.u, obs.v))
                rows["marker_m"].append(obs.position_m)
                if camera_rotation is not None:
                    rows["enc_xdot"].append((camera_rotation.T @ robot.jacobian(q_now) @ enc)[:dims])
    except BaseException:
        arm.stop()
        raise
    arm.stop()
    out = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    k = camera.intrinsics
    out["intrinsics"] = np.array([k.width, k.height, k.fx, k.fy, k.cx, k.cy], dtype=float)
    out["lost_frames"] = np.array(lost)
    return out
