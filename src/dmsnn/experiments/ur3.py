"""``dmsnn reproduce ur3-planar | ur3-spatial``: paper §IV, in MuJoCo with a rendered RGB-D camera.

Babbling (joint-space moves toward random targets, kappa_theta random per target, sensor
at 25 Hz) → marker tracking + first-order filter → camera-frame velocity (finite
differences of the filtered position) and encoder joint velocity → dataset (saved) →
STDP training → visual servoing to 20 random reachable targets given in the image
(+ depth), with the DMSNN and with the analytic baseline (known camera model × robot
Jacobian) in the same loop.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..config import validate
from ..control.controllers import DmsnnController, LinearMapController, PinvController
from ..control.visual_servo import VisualServoSettings, summarize, visual_servo_trial
from ..errors import ModelFileError
from ..modelio import NPZ_READ_ERRORS, atomic_write, save_model, write_json, write_text
from ..robots import JointSubset, make_robot
from ..sensing import Camera, FirstOrderFilter, MarkerLost, MarkerTracker, Observation, RobotArm
from ..training.datasets import Samples
from ..training.trainer import TrainingRun, train_samples
from . import figures

DATASET_VERSION = 1


def make_scene(cfg: Mapping[str, Any]):
    """The MuJoCo UR3 + camera for a config (imported here: the rest of dmsnn runs without MuJoCo)."""
    from ..sim.mujoco_ur3 import MujocoUR3

    return MujocoUR3(cfg["camera"], cfg["robot"]["home_deg"], np.random.default_rng(cfg["training"]["seed"] + 7))


def _full(robot: JointSubset, q_active: np.ndarray) -> np.ndarray:
    return np.rad2deg(robot.full(q_active))


def record_babbling(
    cfg: Mapping[str, Any],
    arm: RobotArm,
    camera: Camera,
    robot: JointSubset,
    n: int,
    rng: np.random.Generator,
    camera_rotation: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Motor babbling from the arm's current pose: ``n`` samples at ``training.babbling.sample_rate_hz``.

    Only the :class:`RobotArm` and :class:`Camera` interfaces are used, so a real arm and camera
    record the same dataset. Linear joint-space moves toward random targets inside the joint
    ranges at kappa_theta drawn per target; each sample: encoder angles, encoder joint velocity,
    and the camera-frame marker velocity from the filtered positions. ``camera_rotation`` (the
    known base→camera rotation, OpenCV axes) adds ``enc_xdot``, the encoder-derived camera
    velocity, for the comparison figure only; without it that key is absent.
    """
    bab = cfg["training"]["babbling"]
    dt = 1.0 / bab["sample_rate_hz"]
    dims = VisualServoSettings.from_config(cfg).dims
    tracker = MarkerTracker.from_config(cfg["vision"])
    filt = FirstOrderFilter(cfg["vision"]["filter_lambda"])
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    target, kappa = robot.sample_joints(rng, 1)[0], rng.uniform(*bab["kappa_range_rad_s"])
    keys = ["theta", "xdot", "thetadot", "raw", "filtered", "time"] + (
        ["enc_xdot"] if camera_rotation is not None else []
    )
    rows: dict[str, list] = {k: [] for k in keys}
    lost = 0
    while len(rows["theta"]) < n:
        q_now = arm.read_joints()[robot.active]
        err = target - q_now
        dist = float(np.linalg.norm(err))
        if dist < 1e-2:
            target, kappa = robot.sample_joints(rng, 1)[0], rng.uniform(*bab["kappa_range_rad_s"])
            continue
        omega = kappa * err / dist if kappa * dt < dist else err / dt
        qd = np.zeros(arm.n_joints)
        qd[robot.active] = omega
        arm.send_velocity(qd)
        arm.wait(dt)
        q_next = np.clip(arm.read_joints()[robot.active], lo - 0.05, hi + 0.05)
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
            if camera_rotation is not None:
                rows["enc_xdot"].append((camera_rotation.T @ robot.jacobian(q_now) @ enc)[:dims])
    arm.stop()
    out = {k: np.asarray(v) for k, v in rows.items()}
    out["lost_frames"] = np.array(lost)
    return out


def save_dataset(path: Path, data: Mapping[str, np.ndarray], cfg: Mapping[str, Any]) -> Path:
    meta = np.frombuffer(repr((DATASET_VERSION, cfg["robot"], cfg["camera"], cfg["vision"])).encode(), dtype=np.uint8)
    return atomic_write(path, lambda fh: np.savez_compressed(fh, meta=meta, **data))


def load_dataset(path: Path, cfg: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """A recorded babbling dataset; ModelFileError if it is missing, corrupt, or recorded with another
    robot/camera/vision setup."""
    if not Path(path).is_file():
        raise ModelFileError(f"babbling dataset {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except NPZ_READ_ERRORS as exc:
        raise ModelFileError(f"babbling dataset {path} is corrupt ({type(exc).__name__}: {exc})") from exc
    expected = repr((DATASET_VERSION, cfg["robot"], cfg["camera"], cfg["vision"]))
    if bytes(data.pop("meta", b"")).decode(errors="replace") != expected:
        raise ModelFileError(f"babbling dataset {path} was recorded with another robot, camera or vision setup")
    n_joints = len(cfg["robot"]["active_joints"])
    dims = VisualServoSettings.from_config(cfg).dims
    columns = {
        "theta": n_joints,
        "thetadot": n_joints,
        "xdot": dims,
        "raw": dims,
        "filtered": dims,
        "enc_xdot": dims,
        "time": None,
    }
    n = len(data["theta"]) if "theta" in data else 0
    for key, width in columns.items():
        shape = (n,) if width is None else (n, width)
        arr = data.get(key)
        if arr is None and key == "enc_xdot":  # optional: recorded only with a known camera model
            continue
        if arr is None or arr.shape != shape or not np.all(np.isfinite(arr)):
            got = (
                "missing"
                if arr is None
                else f"shape {arr.shape}" + ("" if np.all(np.isfinite(arr)) else " with NaN/inf")
            )
            raise ModelFileError(f"babbling dataset {path}: {key} must be a finite array of shape {shape}, got {got}")
    if n == 0 or "lost_frames" not in data:
        raise ModelFileError(f"babbling dataset {path} holds no samples or no lost_frames count")
    return data


def record_dataset(
    cfg: Mapping[str, Any], scene: Any, robot: JointSubset, record_to: Path, progress: bool = False
) -> dict[str, np.ndarray]:
    """``training.iterations`` samples of rendered babbling from a random start, saved to ``record_to``."""
    n_iter = cfg["training"]["iterations"]
    if progress:
        print(f"babbling: {n_iter} samples at {cfg['training']['babbling']['sample_rate_hz']:g} Hz (rendered) ...")
    rng = np.random.default_rng(cfg["training"]["seed"])
    scene.reset(_full(robot, robot.sample_joints(rng, 1)[0]))  # a random start: the simulator can place the arm
    data = record_babbling(cfg, scene, scene, robot, n_iter, rng, scene.camera_rotation_cv)
    save_dataset(record_to, data, cfg)
    return data


def train_from_camera(
    cfg: Mapping[str, Any], dataset: str | Path | None, record_to: Path, progress: bool = False
) -> TrainingRun:
    """A UR3 model as ``dmsnn reproduce`` trains it: on camera-frame velocities from (recorded or new) rendered
    babbling."""
    cfg = validate(cfg)
    robot = make_robot(cfg["robot"])
    if dataset is not None:  # no simulator needed (a dataset may come from a real arm and camera)
        data = load_dataset(Path(dataset), cfg)
    else:
        scene = make_scene(cfg)
        try:
            data = record_dataset(cfg, scene, robot, record_to, progress)
        finally:
            scene.close()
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


def make_targets(cfg: Mapping[str, Any], scene: Any, robot: JointSubset) -> list[tuple[np.ndarray, Observation]]:
    """Seeded (start joints, target observation): each target is what the camera sees with the arm at a random pose."""
    rng = np.random.default_rng(cfg["visual_servo"]["seed"])
    tracker = MarkerTracker.from_config(cfg["vision"])
    pairs = []
    while len(pairs) < cfg["visual_servo"]["targets"]:
        start, goal = robot.sample_joints(rng, 2)
        scene.reset(_full(robot, goal))
        try:
            pairs.append((start, tracker.detect(scene.capture())))
        except MarkerLost:
            continue
    return pairs


def controllers_for(cfg: Mapping[str, Any], scene: Any, robot: JointSubset, model: Any) -> dict[str, Any]:
    """The DMSNN, the analytic baseline (known camera model x robot Jacobian) and the linear reference map."""
    rot = scene.camera_rotation_cv
    dims = VisualServoSettings.from_config(cfg).dims
    return {
        "dmsnn": DmsnnController(model),
        "analytic": PinvController(robot, jacobian=lambda q: (rot.T @ robot.jacobian(q))[:dims]),
        "linear": LinearMapController(model.linear_map),
    }


def servo_all(
    cfg: Mapping[str, Any], scene: Any, robot: JointSubset, controllers: Mapping[str, Any], progress: bool = True
) -> dict[str, list]:
    """Every controller to the same seeded targets from the same starts; the first DMSNN run keeps GIF frames."""
    settings = VisualServoSettings.from_config(cfg)
    tracker = MarkerTracker.from_config(cfg["vision"])
    pairs = make_targets(cfg, scene, robot)
    trials: dict[str, list] = {}
    for name, ctrl in controllers.items():
        trials[name] = []
        for k, (start, target) in enumerate(pairs):
            scene.reset(_full(robot, start))
            stride = cfg["visual_servo"]["gif_stride"] if (name == "dmsnn" and k == 0) else 0
            trial = visual_servo_trial(scene, scene, tracker, ctrl, robot.active, target, settings, gif_stride=stride)
            trials[name].append(trial)
            if progress:
                print(
                    f"  {name} target {k}: {'reached' if trial.success else 'LOST' if trial.lost else 'not reached'}"
                    f" in {trial.times_s[-1] if len(trial.times_s) else 0:.2f} s, final error "
                    f"{trial.final_error_px:.1f} px"
                )
    return trials


def servo_model(
    model: Any, targets: int, seed: int, controller: str = "dmsnn", progress: bool = False
) -> dict[str, Any]:
    """``dmsnn servo`` for a UR3 model: the visual-servo protocol in MuJoCo with the model's own config.

    ``controller``: "dmsnn", "analytic" (alias "pinv": camera model x UR3 Jacobian) or "linear".
    """
    name = "analytic" if controller == "pinv" else controller
    cfg = validate({**model.config, "visual_servo": {**model.config["visual_servo"], "targets": targets, "seed": seed}})
    robot = make_robot(cfg["robot"])
    scene = make_scene(cfg)
    try:
        controllers = controllers_for(cfg, scene, robot, model)
        if name not in controllers:
            raise ValueError(f"controller must be one of {sorted(controllers)} or 'pinv', got {controller!r}")
        trials = servo_all(cfg, scene, robot, {name: controllers[name]}, progress)
    finally:
        scene.close()
    return {"controller": name, **summarize(trials[name], cfg["visual_servo"]["task"] == "spatial")}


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
    scene = make_scene(cfg)
    if dataset is not None:
        data = load_dataset(Path(dataset), cfg)
    else:
        data = record_dataset(cfg, scene, robot, out / "babbling.npz", progress)
    t_babble = time.perf_counter() - t0
    samples = Samples(data["theta"], data["xdot"], data["thetadot"])
    run = train_samples(cfg, robot.joint_ranges_rad, samples, progress=progress)
    model = run.model
    save_model(model, out / "model.npz")
    trials = servo_all(cfg, scene, robot, controllers_for(cfg, scene, robot, model), progress)
    scene.close()
    tag = "4dof" if spatial else "3dof"
    _figures(cfg, out, tag, data, run, trials, spatial)
    results = {
        "experiment": cfg["experiment"]["name"] if "experiment" in cfg else tag,
        "quick": quick,
        "config": cfg,
        **{name: summarize(v, spatial) for name, v in trials.items()},
        "babbling": {
            "samples": int(len(samples)),
            "lost_frames": int(data["lost_frames"]),
            "camera_vs_encoder_velocity_rms_m_s": float(np.sqrt(np.mean((data["xdot"] - data["enc_xdot"]) ** 2))),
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


def _figures(
    cfg: Mapping[str, Any],
    out: Path,
    tag: str,
    data: Mapping[str, np.ndarray],
    run: Any,
    trials: Mapping[str, list],
    spatial: bool,
) -> None:
    figures.plot_babbling(data["filtered"], out / f"train_{tag}.png")
    figures.plot_velocity_comparison(data["time"], data["xdot"], data["enc_xdot"], out / f"filter_{tag}.png")
    spec = run.model.spec
    whitened = cfg["network"]["xdot_whitening"]

    def label(name: str) -> str:
        return f"{name} (whitened)" if whitened and name.startswith("xdot") else name

    ins = [(label(b.name), spec.slices[b.name].start, spec.slices[b.name].stop) for b in spec.inputs]
    outs = [
        (b.name, spec.slices[b.name].start - spec.n_inputs, spec.slices[b.name].stop - spec.n_inputs)
        for b in spec.outputs
    ]
    snaps = dict(run.checkpoints)
    n = cfg["training"]["iterations"]
    early = min(snaps, key=lambda it: abs(it - (n // 2 if not spatial else 4 * n // 9)))
    figures.plot_weights(
        [(early, snaps[early].exc), (n, snaps[n].exc)],
        ins,
        outs,
        out / "weights_update.png",
        vmax=cfg["network"]["synapses"]["c_e"],
    )
    figures.plot_error_traces(
        {k: [(t.times_s, np.linalg.norm(t.pixel_error, axis=1)) for t in v] for k, v in trials.items()},
        cfg["visual_servo"]["success_px"],
        out / f"{tag}_servoing.png",
    )
    first = trials["dmsnn"][0]
    frames = [figures.mark_target(f, first.target_px) for f in first.frames]
    if frames:
        figures.write_gif(
            frames,
            out / f"{tag}_servo.gif",
            fps=int(round(1.0 / (cfg["control"]["period_ms"] / 1e3 * cfg["visual_servo"]["gif_stride"]))),
        )


def report_markdown(results: Mapping[str, Any], spatial: bool) -> str:
    cfg = results["config"]
    crit = f"within {cfg['visual_servo']['success_px']:g} px in each image coordinate" + (
        f" and {cfg['visual_servo']['success_depth_mm']:g} mm in depth" if spatial else ""
    )
    lines = [
        f"# {results['experiment']} (paper §IV), MuJoCo + rendered RGB-D camera",
        "",
        f"{cfg['visual_servo']['targets']} random reachable targets (seed {cfg['visual_servo']['seed']}), "
        f"success = {crit} "
        f"within {cfg['visual_servo']['max_time_s']:g} s; {cfg['network']['neurons_per_bundle']} neurons per bundle, "
        f"{cfg['training']['iterations']} iterations.",
        "",
        "| controller | success | median time to reach (s) | median final error (px) | lost |",
        "|---|---|---|---|---|",
    ]
    for name in ("dmsnn", "analytic", "linear"):
        s = results[name]
        lines.append(
            f"| {name} | {s['success_rate']:.0%} | {s['median_time_to_reach_s']:.2f} | "
            f"{np.median(s['final_error_px']):.2f} | {s['n_lost']} |"
        )
    b = results["babbling"]
    lines += [
        "",
        f"Babbling: {b['samples']} samples, {b['lost_frames']} frames without the marker; rms difference "
        f"camera vs encoder-derived velocity {1e3 * b['camera_vs_encoder_velocity_rms_m_s']:.1f} mm/s.",
        f"Wall time {results['timing']['wall_s']:.0f} s (babbling {results['timing']['babbling_s']:.0f} s).",
        "",
    ]
    return "\n".join(lines)
