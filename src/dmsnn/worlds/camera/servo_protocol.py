"""The visual-servo protocol on any :class:`RobotArm` + :class:`Camera`: targets, controllers, trials.

Targets are what the camera saw during babbling (pixel and depth of the marker), drawn with
``visual_servo.seed``: reachable by construction, and no pose is ever placed by hand. Each trial
first drives the arm to a seeded random start posture inside the joint ranges (a commanded joint
motion, :func:`~.babbling.move_to`), then servos, every command clipped at the task's joint ranges
(``robot.joint_ranges_deg``; :mod:`dmsnn.control.joint_limits`). A target may also be given in the image
(:func:`pixel_target`); that trial starts from wherever the arm stands.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ...config import CONTROLLERS
from ...control.controllers import LinearMapController, PinvController
from ...control.observer import ServoObserver
from ...control.online_learning import dmsnn_controller
from ...control.protocol import run_targets
from ...control.visual_servo import VisualServoSettings, VisualTrial
from ...errors import ConfigError, DmsnnError, ModelFileError
from ...robots import Kinematics, make_robot
from ...sensing import Camera, CameraIntrinsics, MarkerTracker, Observation, RobotArm
from ...sensing.latency import Latency
from .babbling import MotionTimeout, MoveSettings, move_to
from .dataset import consecutive_rows, require_observations
from .world import CameraTrials, ServoTask


def _same_intrinsics(recorded: np.ndarray, live: CameraIntrinsics) -> bool:
    now = np.array([live.width, live.height, live.fx, live.fy, live.cx, live.cy], dtype=float)
    return bool(np.allclose(recorded, now, rtol=1e-6, atol=1e-6))


def babbled_targets(
    data: Mapping[str, np.ndarray],
    robot: Kinematics,
    n: int,
    seed: int,
    period_s: float,
    intrinsics: CameraIntrinsics | None = None,
) -> list[ServoTask]:
    """``n`` trials: targets drawn (seeded) from the babbling observations taken inside the joint ranges, and
    random start postures inside the ranges. ``intrinsics``: the camera that will servo, which must be the one
    that recorded (ModelFileError otherwise)."""
    require_observations(data, "drawing targets from the babbled workspace")
    if intrinsics is not None and not _same_intrinsics(data["intrinsics"], intrinsics):
        raise ModelFileError(
            f"the babbling dataset was recorded by a camera with intrinsics {data['intrinsics'].tolist()} "
            f"(width, height, fx, fy, cx, cy), this one has {intrinsics}: its targets do not apply"
        )
    theta = data["theta"]
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    nxt = consecutive_rows(data["time"], period_s)  # row k - 1's frame was taken at row k's posture theta[k]
    inside = np.all((theta[nxt] >= lo) & (theta[nxt] <= hi), axis=1)
    candidates = nxt[inside] - 1
    if len(candidates) < n:
        raise DmsnnError(
            f"the babbling dataset has {len(candidates)} observations inside the joint ranges, fewer than the "
            f"{n} targets asked for"
        )
    rng = np.random.default_rng(seed)
    rows = rng.choice(candidates, size=n, replace=False)
    starts = robot.sample_joints(rng, n)
    px, pos = data["marker_px"], data["marker_m"]
    return [
        ServoTask(start, Observation(float(px[k, 0]), float(px[k, 1]), float(pos[k, 2]), pos[k].copy(), float("nan")))
        for start, k in zip(starts, rows)
    ]


def parse_target_px(text: str) -> tuple[float, float, float | None]:
    """``U,V`` or ``U,V,DEPTH_MM`` (px, px, mm) from ``--target-px``; ConfigError naming the flag."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 3) or not all(np.isfinite(values)):
        raise ConfigError(f"--target-px must be U,V or U,V,DEPTH_MM (pixels, millimetres); got {text!r}")
    return values[0], values[1], values[2] if len(values) == 3 else None


def pixel_target(
    u: float, v: float, depth_mm: float | None, intrinsics: CameraIntrinsics, spatial: bool
) -> Observation:
    """A target given in the image (px) and, for the spatial task, in depth (mm); ConfigError naming
    ``--target-px`` if it lies outside the image or lacks a depth the task needs."""
    w, h = intrinsics.width, intrinsics.height
    if not (0 <= u <= w - 1 and 0 <= v <= h - 1):
        raise ConfigError(
            f"--target-px {u:g},{v:g} lies outside the {w} x {h} image (u in [0, {w - 1}], v in [0, {h - 1}])"
        )
    if depth_mm is None and spatial:
        raise ConfigError("--target-px needs U,V,DEPTH_MM for the spatial task (it servos depth too)")
    if depth_mm is not None and not 0 < depth_mm <= 10_000:
        raise ConfigError(f"--target-px depth must be in (0, 10000] mm; got {depth_mm:g}")
    depth_m = float("nan") if depth_mm is None else depth_mm / 1e3
    return Observation(u, v, depth_m, intrinsics.back_project(u, v, depth_m), float("nan"))


def controllers_for(
    cfg: Mapping[str, Any],
    robot: Kinematics,
    model: Any,
    rotation: np.ndarray | None,
    names: Sequence[str] = CONTROLLERS,
) -> dict[str, Any]:
    """The DMSNN, the analytic baseline ``pinv`` (of Rᵀ J, ``rotation`` R estimated from babbling) and the linear
    reference map, those of ``names``; ``pinv`` needs ``rotation``."""
    dims = VisualServoSettings.from_config(cfg).dims
    rot = None if rotation is None else np.asarray(rotation, float)
    out: dict[str, Any] = {}
    for name in names:
        if name == "dmsnn":
            out[name] = dmsnn_controller(model, cfg["vision"]["filter_lambda"])
        elif name == "pinv":
            if rot is None:
                raise ValueError("the pinv baseline needs the camera rotation")
            out[name] = PinvController(robot, jacobian=lambda q: (rot.T @ robot.jacobian(q))[:dims])
        elif name == "linear":
            out[name] = LinearMapController(model.linear_map)
        else:
            raise ConfigError(f"--controller for an arm's model must be one of {list(CONTROLLERS)}, got {name!r}")
    return out


def run_trials(
    cfg: Mapping[str, Any],
    arm: RobotArm,
    camera: Camera,
    controllers: Mapping[str, Any],
    tasks: Sequence[ServoTask],
    *,
    settings: VisualServoSettings | None = None,
    move: MoveSettings | None = None,
    require_start: bool = True,
    progress: bool = True,
    log: Callable[[str], None] = print,
    observer: ServoObserver | None = None,
    realtime_arm: bool = False,
) -> dict[str, list[VisualTrial]]:
    """Every controller on the same tasks, in order; the first DMSNN trial keeps GIF frames; ``observer`` is shown
    every period; the frames arrive with ``cfg``'s sensor latency (``servo.sensor_delay_ms``), the loop on its clock
    (``servo.rate_hz``; ``realtime_arm``: the arm waits in wall time, a real one).

    ``arm`` exposes the controlled joints only; the servo loop holds them to ``cfg``'s joint ranges. A start
    posture not reached in time raises :class:`MotionTimeout`, or with ``require_start=False`` (a dry run: nothing
    moves) is logged and skipped.
    """
    settings = settings or VisualServoSettings.from_config(cfg)
    move = move or MoveSettings.from_config(cfg)

    def go_to(q: np.ndarray) -> None:
        try:
            move_to(arm, q, move)
        except MotionTimeout as exc:
            if require_start:
                raise
            log(f"  start posture not reached ({exc})")

    def report(name: str, k: int, trial: VisualTrial) -> None:
        log(
            f"  {name} target {k}: {'reached' if trial.success else 'LOST' if trial.lost else 'not reached'}"
            f" in {trial.times_s[-1] if len(trial.times_s) else 0:.2f} s, final error {trial.final_error_px:.1f} px"
            + (f", held at a joint limit for {trial.clipped_steps} periods" if trial.clipped_steps else "")
            + (", ended outside the joint ranges" if trial.ended_outside else "")
            + (f" (last: {trial.lost_reason})" if trial.lost and trial.lost_reason else "")
        )

    ranges = make_robot(cfg["robot"]).joint_ranges_rad
    tracker = MarkerTracker.from_config(cfg["vision"])
    sensor = Latency.from_config(cfg).line(settings.period_s)
    gif_stride = cfg["visual_servo"]["gif_stride"]
    world = CameraTrials(
        arm,
        camera,
        tracker,
        settings,
        ranges,
        go_to,
        "dmsnn",
        gif_stride,
        observer=observer,
        sensor=sensor,
        realtime_arm=realtime_arm,
    )
    return run_targets(world, controllers, tasks, on_trial=report if progress else None)
