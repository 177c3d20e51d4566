"""The camera world's commands: ``dmsnn babble``, ``train`` on camera data and ``servo`` on any arm + camera.

Babbling (joint-space moves toward random targets, kappa_theta random per target, sensor at
25 Hz) → marker tracking + first-order filter → camera-frame velocity and encoder joint velocity
→ dataset (saved) → STDP training; servoing to targets the camera saw during babbling, from start postures the
arm is driven to, with the DMSNN, the analytic baseline (camera rotation by Procrustes from the babbling) and the
linear map in the same loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ...config import validate
from ...control.visual_servo import VisualServoSettings, summarize
from ...errors import ConfigError, DmsnnError, ModelFileError
from ...robots import Kinematics, make_robot
from ...sensing import Camera, RobotArm
from ...sensing.camera import CameraIntrinsics
from ...settings_tree import load_settings
from ...trained import TrainedModel
from ...training.datasets import Samples
from ...training.trainer import TrainingRun, train_samples
from ..base import Checkpoint, Log, ServoRequest
from .babbling import MoveSettings, check_in_ranges, record_babbling
from .calibration import estimate_camera_rotation, rotation_angle_deg
from .dataset import load_dataset, save_dataset
from .devices import open_devices, parse_devices
from .heldout import heldout_metrics
from .scene import make_scene, true_camera_rotation
from .servo_protocol import (
    ServoTask,
    babbled_targets,
    controllers_for,
    parse_target_px,
    pixel_target,
    run_trials,
)

DRY_RUN_SAMPLES = 10  # a dry run babbles this many samples (the arm stands still) ...
DRY_RUN_PERIODS = 10  # ... and gives each motion and servo trial this many control periods


def sample_period_s(cfg: Mapping[str, Any]) -> float:
    """The babbling sample period (s)."""
    return 1.0 / cfg["training"]["babbling"]["sample_rate_hz"]


def babble(
    cfg: Mapping[str, Any], arm: RobotArm, camera: Camera, robot: Kinematics, n: int | None = None
) -> dict[str, np.ndarray]:
    """``n`` (default ``training.iterations``) babbling samples from the arm's current pose, seeded by
    ``training.seed``."""
    n = cfg["training"]["iterations"] if n is None else n
    return record_babbling(cfg, arm, camera, robot, n, np.random.default_rng(cfg["training"]["seed"]))


def babbling_note(cfg: Mapping[str, Any], n: int, where: str) -> str:
    return f"babbling: {n} samples at {cfg['training']['babbling']['sample_rate_hz']:g} Hz on {where} ..."


def train_from_camera(
    cfg: Mapping[str, Any],
    dataset: str | Path | None,
    record_to: Path,
    progress: bool = False,
    on_checkpoint: Checkpoint | None = None,
) -> TrainingRun:
    """A UR3 model trained on camera-frame velocities: from a recorded dataset, or from new babbling in
    MuJoCo (saved to ``record_to``); ``on_checkpoint`` is told every ``training.checkpoint_every`` iterations."""
    cfg = validate(cfg)
    robot = make_robot(cfg["robot"])
    if dataset is not None:  # no simulator needed (a dataset may come from a real arm and camera)
        data = load_dataset(Path(dataset), cfg)
    else:
        if progress:
            print(babbling_note(cfg, cfg["training"]["iterations"], "the MuJoCo arm (rendered)"))
        scene = make_scene(cfg)
        try:
            data = babble(cfg, scene, scene, robot)
        finally:
            scene.close()
        save_dataset(record_to, data, cfg)
    samples = Samples(data["theta"], data["xdot"], data["thetadot"])
    return train_samples(
        load_settings(cfg), robot.joint_ranges_rad, samples, progress=progress, on_checkpoint=on_checkpoint
    )


def babble_command(
    cfg: Mapping[str, Any],
    out: str | Path | None,
    robot: str | None = None,
    camera: str | None = None,
    dry_run: bool = False,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """``dmsnn babble``: record ``training.iterations`` samples on the chosen arm + camera and save them to ``out``
    (a dry run: a few samples, nothing sent, nothing written). Returns the counts and the camera-rotation fit."""
    cfg = validate(cfg)
    choice = parse_devices(robot, camera)
    kin = make_robot(cfg["robot"])
    n = min(cfg["training"]["iterations"], DRY_RUN_SAMPLES) if dry_run else cfg["training"]["iterations"]
    log(babbling_note(cfg, n, choice.describe()) + (" (dry run: no motion is sent)" if dry_run else ""))
    t0 = time.perf_counter()
    with open_devices(cfg, choice, kin, dry_run, log) as dev:
        data = babble(cfg, dev.arm, dev.camera, kin, n)
        truth = None if dev.scene is None else true_camera_rotation(dev.scene)
    summary: dict[str, Any] = {
        "samples": len(data["theta"]),
        "lost_frames": int(data["lost_frames"]),
        "wall_s": time.perf_counter() - t0,
        "dry_run": dry_run,
    }
    log(f"recorded {summary['samples']} samples ({summary['lost_frames']} frames without the marker)")
    if dry_run:
        log("dry run: nothing was sent and no dataset was written")
        return summary
    try:
        cal = estimate_camera_rotation(data, kin, sample_period_s(cfg))
    except DmsnnError as exc:
        log(f"camera rotation not estimated: {exc}")
    else:
        summary["camera_calibration"] = cal.summary()
        note = f"camera rotation fitted: residual {1e3 * cal.residual_rms_m_s:.1f} mm/s ({cal.relative_residual:.1%})"
        if truth is not None:
            summary["camera_calibration"]["error_deg"] = rotation_angle_deg(cal.rotation, truth)
            note += f", {summary['camera_calibration']['error_deg']:.2f} deg from MuJoCo's"
        log(note)
    save_dataset(out, data, cfg)
    log(f"babbling dataset written to {out}")
    return summary


def find_dataset(dataset: str | Path | None, model_path: str | Path, why: str) -> Path:
    """``dataset``, or the babbling run saved beside the model: ``MODEL.babbling.npz`` (``dmsnn train``) or
    ``babbling.npz`` (``dmsnn reproduce``)."""
    if dataset is not None:
        return Path(dataset)
    model = Path(model_path)
    looked = [model.with_name(f"{model.stem}.babbling.npz"), model.with_name("babbling.npz")]
    for path in looked:
        if path.is_file():
            return path
    raise DmsnnError(
        f"{why} needs the babbling run: give --dataset DATA.npz (none beside the model: looked for "
        f"{' and '.join(str(p) for p in looked)})"
    )


def servo_command(
    model: Any,
    model_path: str | Path,
    request: ServoRequest,
    progress: bool = True,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """``dmsnn servo`` for a UR3 model on the chosen arm + camera: ``request.targets`` trials drawn
    (``request.seed``) from the babbling run, or one trial to ``request.target_px`` ("U,V[,DEPTH_MM]") from where
    the arm stands.

    ``request.controller``: "dmsnn", "pinv" (the analytic baseline: the camera rotation estimated from the babbling
    run × the arm's Jacobian) or "linear". A dry run gives each motion and trial a few control periods and sends
    nothing.
    """
    targets, seed, controller, dry_run = request.targets, request.seed, request.controller, request.dry_run
    choice = parse_devices(request.robot, request.camera)
    px = None if request.target_px is None else parse_target_px(request.target_px)
    loop = [part for key, value in request.loop.items() for part in (f"servo.{key}", value)]
    cfg = model.settings.replace("visual_servo.targets", targets, "visual_servo.seed", seed, *loop).to_dict()
    kin = make_robot(cfg["robot"])
    spatial = cfg["visual_servo"]["task"] == "spatial"
    if px is not None:  # against the configured image before any device is opened (again below, on the camera's)
        pixel_target(*px, CameraIntrinsics.configured(cfg["camera"]), spatial)
    period = sample_period_s(cfg)
    data = None
    if px is None or controller == "pinv":
        why = "the analytic baseline (camera rotation)" if px is not None else "--targets (the babbled workspace)"
        data = load_dataset(find_dataset(request.dataset, model_path, why), cfg)
    rotation = estimate_camera_rotation(data, kin, period).rotation if controller == "pinv" else None
    controllers = controllers_for(cfg, kin, model, rotation, [controller])
    settings, move = VisualServoSettings.from_config(cfg), MoveSettings.from_config(cfg)
    if dry_run:
        settings = replace(settings, max_time_s=DRY_RUN_PERIODS * settings.period_s)
        move = replace(move, timeout_s=DRY_RUN_PERIODS * move.period_s)
    with open_devices(cfg, choice, kin, dry_run, log) as dev:
        check_in_ranges(dev.arm.read_joints(), kin)
        if px is not None:
            tasks = [ServoTask(None, pixel_target(*px, dev.camera.intrinsics, spatial))]
        else:
            tasks = babbled_targets(data, kin, targets, seed, period, dev.camera.intrinsics)
        dry = " (dry run)" if dry_run else ""
        log(f"servoing on {choice.describe()}: {len(tasks)} target(s), {controller}{dry}")
        trials = run_trials(
            cfg,
            dev.arm,
            dev.camera,
            controllers,
            tasks,
            settings=settings,
            move=move,
            require_start=not dry_run,
            progress=progress,
            log=log,
            observer=request.observer,
            realtime_arm=not choice.simulated,
        )
    summary = summarize(trials[controller], spatial, settings.rate.rate_hz)
    return {"controller": controller, **summary, "dry_run": dry_run}


@dataclass(frozen=True)
class CameraWorld:
    """``world.kind = "camera"``: an arm seen by an RGB-D camera, in MuJoCo or on the real UR3 + RealSense;
    training samples come from babbling seen by the camera (recorded, or read from ``--dataset``), and the servo
    protocol is ``[visual_servo]``'s."""

    cfg: Mapping[str, Any]
    kind: ClassVar[str] = "camera"
    protocol_section: ClassVar[str] = "visual_servo"
    takes_dataset: ClassVar[bool] = True

    def train(
        self,
        dataset: str | Path | None,
        record_to: Path,
        progress: bool,
        log: Log,
        on_checkpoint: Checkpoint | None = None,
    ) -> TrainingRun:
        run = train_from_camera(self.cfg, dataset, record_to, progress=progress, on_checkpoint=on_checkpoint)
        if dataset is None:
            log(f"babbling dataset written to {record_to}")
        return run

    def babble(self, out: str | Path | None, robot: str | None, camera: str | None, dry_run: bool, log: Log) -> None:
        babble_command(self.cfg, out, robot, camera, dry_run, log)

    def servo(self, model: TrainedModel, model_path: str | Path, request: ServoRequest, log: Log) -> dict[str, Any]:
        request.refuse_cable_flags(self.kind)
        model.robot  # noqa: B018 -- a model trained on a custom robot is refused here, before any work
        summary = servo_command(model, model_path, request, log=log)
        log(
            f"{summary['controller']} visual servoing: success {summary['success_rate']:.0%} of "
            f"{summary['n_targets']} targets, median time to reach {summary['median_time_to_reach_s']:.2f} s"
        )
        return summary

    def sweep_data(
        self, dataset: str | Path | None, loaded: dict[str, dict[str, np.ndarray]], where: str
    ) -> dict[str, np.ndarray] | None:
        if dataset is None:
            raise ConfigError(
                "a UR3 sweep trains on a recorded babbling run: give --dataset DIR/babbling.npz (written by 'dmsnn "
                "reproduce ur3-planar --out DIR' or 'dmsnn train ... --out M.npz' as M.babbling.npz)"
            )
        setup = repr((self.cfg["robot"], self.cfg["camera"], self.cfg["vision"]))
        if setup not in loaded:
            try:
                data = load_dataset(Path(dataset), self.cfg)
            except ModelFileError as exc:
                raise ModelFileError(f"{where}: {exc}") from exc
            loaded[setup] = {k: data[k] for k in ("theta", "xdot", "thetadot")}
        return loaded[setup]

    def sweep_run(self, data: Mapping[str, np.ndarray] | None) -> dict[str, Any]:
        return heldout_metrics(self.cfg, data)
