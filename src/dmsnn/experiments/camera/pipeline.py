"""Paper §IV, ``dmsnn reproduce ur3-planar`` / ``ur3-spatial``: babbling in MuJoCo seen by the rendered camera,
training, visual servoing with the DMSNN and both baselines, the figures and the report. Only this experiment reads
MuJoCo's ground truth, to report the camera-rotation estimate's error. The world's parts are
:mod:`dmsnn.worlds.camera`."""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...config import validate
from ...control.visual_servo import VisualServoSettings, summarize
from ...modelio import save_model
from ...outputs import write_json, write_text
from ...robots import make_robot
from ...settings_tree import load_settings
from ...training.datasets import Samples
from ...training.trainer import train_samples
from ...worlds.camera import (
    babble,
    babbled_targets,
    babbling_note,
    controllers_for,
    encoder_camera_velocity,
    estimate_camera_rotation,
    load_dataset,
    make_scene,
    rotation_angle_deg,
    run_trials,
    sample_period_s,
    save_dataset,
    true_camera_rotation,
)
from .report import report_markdown, write_figures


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
                print(babbling_note(cfg, cfg["training"]["iterations"], "the MuJoCo arm (rendered)"))
            data = babble(cfg, arm, camera, robot)
            save_dataset(out / "babbling.npz", data, cfg)
        t_babble = time.perf_counter() - t0
        cal = estimate_camera_rotation(data, robot, period)
        truth = true_camera_rotation(scene)  # for the report only
        error_deg = rotation_angle_deg(cal.rotation, truth)
        if progress:
            print(f"camera rotation from the babbling: {error_deg:.2f} deg from MuJoCo's")
        samples = Samples(data["theta"], data["xdot"], data["thetadot"])
        settings = load_settings(cfg)
        run = train_samples(settings, robot.joint_ranges_rad, samples, progress=progress, keep_checkpoints=True)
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
