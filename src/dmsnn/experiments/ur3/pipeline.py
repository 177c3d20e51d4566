"""The UR3 commands: ``dmsnn babble``, ``train`` on camera data, ``servo`` on any arm + camera, ``reproduce ur3-*``.

Babbling (joint-space moves toward random targets, kappa_theta random per target, sensor at
25 Hz) → marker tracking + first-order filter → camera-frame velocity and encoder joint velocity
→ dataset (saved) → camera rotation by Procrustes (the analytic baseline's camera model) → STDP
training → visual servoing to targets the camera saw during babbling, from start postures the arm
is driven to, with the DMSNN, the analytic baseline and the linear map in the same loop. Only
``reproduce`` reads MuJoCo's ground truth, to report the rotation estimate's error.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ...config import validate
from ...control.visual_servo import VisualServoSettings, summarize
from ...errors import DmsnnError
from ...modelio import save_model, write_json, write_text
from ...robots import Kinematics, make_robot
from ...sensing import Camera, RobotArm
from ...sensing.camera import CameraIntrinsics
from ...training.datasets import Samples
from ...training.trainer import TrainingRun, train_samples
from .babbling import MoveSettings, check_in_ranges, record_babbling
from .calibration import encoder_camera_velocity, estimate_camera_rotation, rotation_angle_deg
from .dataset import load_dataset, save_dataset
from .devices import open_devices, parse_devices
from .report import report_markdown, write_figures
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


def _babbling_note(cfg: Mapping[str, Any], n: int, where: str) -> str:
    return f"babbling: {n} samples at {cfg['training']['babbling']['sample_rate_hz']:g} Hz on {where} ..."


def train_from_camera(
    cfg: Mapping[str, Any], dataset: str | Path | None, record_to: Path, progress: bool = False
) -> TrainingRun:
    """A UR3 model trained on camera-frame velocities: from a recorded dataset, or from new babbling in
    MuJoCo (saved to ``record_to``)."""
    cfg = validate(cfg)
    robot = make_robot(cfg["robot"])
    if dataset is not None:  # no simulator needed (a dataset may come from a real arm and camera)
        data = load_dataset(Path(dataset), cfg)
    else:
        if progress:
            print(_babbling_note(cfg, cfg["training"]["iterations"], "the MuJoCo arm (rendered)"))
        scene = make_scene(cfg)
        try:
            data = babble(cfg, scene, scene, robot)
        finally:
            scene.close()
        save_dataset(record_to, data, cfg)
    return train_samples(
        cfg, robot.joint_ranges_rad, Samples(data["theta"], data["xdot"], data["thetadot"]), progress=progress
    )


def quick_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    out = {
        **cfg,
        "training": {**cfg["training"], "iterations": 1500, "checkpoint_every": 750},
        "visual_servo": {**cfg["visual_servo"], "targets": 3, "max_time_s": 12.0},
    }
    return validate(out)


def reproduce(
    cfg: Mapping[str, Any],
    out_dir: str | Path,
    quick: bool = False,
    dataset: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """The whole §IV experiment for one UR3 preset; writes results.json, report.md, figures, GIF, dataset, model."""
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = quick_config(cfg) if quick else validate(cfg)
    robot = make_robot(cfg["robot"])
    spatial = cfg["visual_servo"]["task"] == "spatial"
    period = sample_period_s(cfg)
    scene = make_scene(cfg)
    try:
        arm, camera = scene, scene
        if dataset is not None:
            data = load_dataset(Path(dataset), cfg)
        else:
            if progress:
                print(_babbling_note(cfg, cfg["training"]["iterations"], "the MuJoCo arm (rendered)"))
            data = babble(cfg, arm, camera, robot)
            save_dataset(out / "babbling.npz", data, cfg)
        t_babble = time.perf_counter() - t0
        cal = estimate_camera_rotation(data, robot, period)
        truth = true_camera_rotation(scene)  # for the report only
        error_deg = rotation_angle_deg(cal.rotation, truth)
        if progress:
            print(f"camera rotation from the babbling: {error_deg:.2f} deg from MuJoCo's")
        samples = Samples(data["theta"], data["xdot"], data["thetadot"])
        run = train_samples(cfg, robot.joint_ranges_rad, samples, progress=progress, keep_checkpoints=True)
        model = run.model
        save_model(model, out / "model.npz")
        vs = cfg["visual_servo"]
        tasks = babbled_targets(data, robot, vs["targets"], vs["seed"], period, camera.intrinsics)
        controllers = controllers_for(cfg, robot, model, cal.rotation)
        trials = run_trials(cfg, arm, camera, controllers, tasks, progress=progress)
    finally:
        scene.close()
    tag = "4dof" if spatial else "3dof"
    enc_xdot = encoder_camera_velocity(data, robot, cal.rotation, VisualServoSettings.from_config(cfg).dims)
    write_figures(cfg, out, tag, data, enc_xdot, run, trials, spatial)
    results = {
        "experiment": cfg["experiment"]["name"] if "experiment" in cfg else tag,
        "quick": quick,
        "config": cfg,
        **{name: summarize(v, spatial) for name, v in trials.items()},
        "babbling": {
            "samples": int(len(samples)),
            "lost_frames": int(data["lost_frames"]),
            "camera_vs_encoder_velocity_rms_m_s": float(np.sqrt(np.mean((data["xdot"] - enc_xdot) ** 2))),
        },
        "camera_calibration": {
            **cal.summary(),
            "error_deg": error_deg,
            "true_rotation": truth.tolist(),
        },
        "timing": {
            "babbling_s": t_babble,
            "train_ms_per_iteration": run.ms_per_iteration,
            "wall_s": time.perf_counter() - t0,
        },
    }
    write_json(out / "results.json", results)
    write_text(out / "report.md", report_markdown(results, spatial))
    return results


def _check_ur3(cfg: Mapping[str, Any], command: str) -> None:
    if cfg["world"]["kind"] != "camera":
        raise DmsnnError(
            f'{command} needs a UR3 config of the camera world (ur3-planar, ur3-spatial: world.kind = "camera"); '
            f"got world.kind {cfg['world']['kind']!r}"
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
    _check_ur3(cfg, "dmsnn babble")
    choice = parse_devices(robot, camera)
    kin = make_robot(cfg["robot"])
    n = min(cfg["training"]["iterations"], DRY_RUN_SAMPLES) if dry_run else cfg["training"]["iterations"]
    log(_babbling_note(cfg, n, choice.describe()) + (" (dry run: no motion is sent)" if dry_run else ""))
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
    *,
    targets: int,
    seed: int,
    robot: str | None = None,
    camera: str | None = None,
    target_px: str | None = None,
    controller: str = "dmsnn",
    dataset: str | Path | None = None,
    dry_run: bool = False,
    progress: bool = True,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """``dmsnn servo`` for a UR3 model on the chosen arm + camera: ``targets`` trials drawn (``seed``) from the
    babbling run, or one trial to ``target_px`` ("U,V[,DEPTH_MM]") from where the arm stands.

    ``controller``: "dmsnn", "pinv" (the analytic baseline: the camera rotation estimated from the babbling run ×
    the arm's Jacobian) or "linear". A dry run gives each motion and trial a few control periods and sends nothing.
    """
    choice = parse_devices(robot, camera)
    px = None if target_px is None else parse_target_px(target_px)
    cfg = validate({**model.config, "visual_servo": {**model.config["visual_servo"], "targets": targets, "seed": seed}})
    kin = make_robot(cfg["robot"])
    spatial = cfg["visual_servo"]["task"] == "spatial"
    if px is not None:  # against the configured image before any device is opened (again below, on the camera's)
        pixel_target(*px, CameraIntrinsics.configured(cfg["camera"]), spatial)
    period = sample_period_s(cfg)
    data = None
    if px is None or controller == "pinv":
        why = "the analytic baseline (camera rotation)" if px is not None else "--targets (the babbled workspace)"
        data = load_dataset(find_dataset(dataset, model_path, why), cfg)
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
        )
    return {"controller": controller, **summarize(trials[controller], spatial), "dry_run": dry_run}
