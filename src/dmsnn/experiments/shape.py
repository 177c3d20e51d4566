"""``dmsnn reproduce shape``: shape servoing of the cable (not in the paper: its future work; docs/shape.md).

The network is trained on the preset's own babbling for each training seed and servoes the shipped cable to the
shapes of target seeds 100 and 200 (20 each), beside the three baselines in the same loop (Broyden, the
finite-difference Jacobian oracle, the least-squares map of the babbling). The first model then servoes the far
target set of the same target seeds (``shape_servo.target_set = "far"``: starts at least ``far_min_rms_mm`` from
their target, where a local estimate is weakest) beside the three baselines, and two changed worlds it was not
trained on (:data:`VARIANTS`: the soft cable, the camera rolled 90°), frozen and adapting, beside Broyden and its own
linear map. Writes ``results.json``, ``report.md``,
``rms_vs_step.png`` (median contour RMS per step of each controller), ``contours.png`` (start, path and target of a
few trials over the camera's image) and ``camera.gif`` (the camera's frames of the first model's first trial on the
first target seed, the target contour drawn over them).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..config import SHAPE_CONTROLLERS, load_config
from ..modelio import save_model
from ..outputs import write_json, write_text
from ..plotting import new_figure, save_figure, save_gif
from ..trained import TrainedModel
from ..worlds import make_world
from ..worlds.cable import CableCamera, OrthoGeometry, ShapeTask, TrialResult
from ..worlds.cable.film import trial_frames
from ..worlds.cable.world import CableWorld, summarize, with_cable

TARGET_SEEDS = (100, 200)
TRAINING_SEEDS = (0, 1, 2)
VARIANTS = {"soft": "cable-shape-soft", "rolled camera": "cable-shape-rolled"}
"""The changed worlds the first model servoes (row object "<name> (trained on shipped)"): the soft cable, which
moves the shapes but hardly the map, and the camera rolled 90 degrees, which turns the map."""
VARIANT_CONTROLLERS = ("dmsnn", "dmsnn-adapting", "broyden", "linear")
BASELINES = tuple(c for c in SHAPE_CONTROLLERS if not c.startswith("dmsnn"))
FAR_OBJECT = "shipped, far targets"  # the rows of the far target set (the first model and every baseline)
QUICK = ["shape_servo.babble_samples=600", "training.iterations=1500", "shape_servo.targets=3"]


def _row(obj: str, name: str, seed: int, target_seed: int, trials: list[TrialResult]) -> dict[str, Any]:
    s = summarize(name, trials)
    kept = ("success_rate", "median_steps", "final_contour_rms_mm", "n_targets", "stops")
    return {
        "object": obj,
        "controller": name,
        "training_seed": seed,
        "target_seed": target_seed,
        **{k: s[k] for k in kept},
    }


def reproduce(
    cfg: Mapping[str, Any], out_dir: str | Path, quick: bool = False, dataset: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """The shape experiment for a cable config (``dataset``: the first training seed's babbling run, reused)."""
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(cfg, QUICK if quick else [])
    seeds = TRAINING_SEEDS[:1] if quick else TRAINING_SEEDS
    n = cfg["shape_servo"]["targets"]
    log = print if progress else (lambda line: None)
    rows: list[dict[str, Any]] = []
    curves: dict[str, list[list[float]]] = {}
    first: dict[str, Any] = {}
    for seed in seeds:
        seeded = load_config(cfg, [f"training.seed={seed}"])
        world = make_world(seeded)
        run = world.train(dataset if seed == seeds[0] else None, out / f"babbling_seed{seed}.npz", progress, log)
        save_model(run.model, out / f"model_seed{seed}.npz")
        names = ["dmsnn", *BASELINES] if seed == seeds[0] else ["dmsnn"]
        for target_seed in TARGET_SEEDS:
            kept: list[tuple[ShapeTask, TrialResult]] = []
            trials = world.run(run.model, names, n, target_seed, progress, on_trial=_keeper(kept))
            for name, results in trials.items():
                rows.append(_row("shipped", name, seed, target_seed, results))
                if target_seed == TARGET_SEEDS[0] and (seed == seeds[0] or name == "dmsnn"):
                    curves.setdefault(name, []).extend(r.rms_m for r in results)
            if seed == seeds[0] and target_seed == TARGET_SEEDS[0]:
                first = {"world": world, "trials": kept}
        if seed == seeds[0]:
            first["model"] = run.model
    far = first["world"].with_target_set("far")
    for target_seed in TARGET_SEEDS:
        trials = far.run(first["model"], ["dmsnn", *BASELINES], n, target_seed, progress)
        rows += [_row(FAR_OBJECT, name, seeds[0], target_seed, r) for name, r in trials.items()]
    for label, preset in VARIANTS.items():
        variant = make_world(with_cable(first["model"].settings.to_dict(), preset))
        for target_seed in TARGET_SEEDS:
            trials = variant.run(first["model"], list(VARIANT_CONTROLLERS), n, target_seed, progress)
            obj = f"{label} (trained on shipped)"
            rows += [_row(obj, name, seeds[0], target_seed, r) for name, r in trials.items()]
    figures = [rms_figure(curves, cfg["shape_servo"]["success_rms_mm"], out / "rms_vs_step.png")]
    figures.append(contours_figure(first["world"], first["trials"], out / "contours.png"))
    figures.append(camera_gif(first["world"], first["model"], first["trials"][0][0], out / "camera.gif"))
    results = {
        "experiment": "shape",
        "quick": quick,
        "config": cfg,
        "rows": rows,
        "dmsnn_over_training_seeds": _over_seeds(rows),
        "figures": [p.name for p in figures],
        "wall_s": time.perf_counter() - t0,
    }
    write_json(out / "results.json", results)
    write_text(out / "report.md", report_markdown(results))
    return results


def _keeper(kept: list[tuple[ShapeTask, TrialResult]]):
    """An ``on_trial`` that keeps the network's first three trials (task and result) in ``kept``."""

    def keep(name: str, task: ShapeTask, result: TrialResult) -> None:
        if name == "dmsnn" and len(kept) < 3:
            kept.append((task, result))

    return keep


def _over_seeds(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The network on the shipped cable: mean and range of success over training seeds, per target seed."""
    out = {}
    for target_seed in TARGET_SEEDS:
        rates = [r["success_rate"] for r in rows if r["controller"] == "dmsnn" and r["object"] == "shipped"
                 and r["target_seed"] == target_seed]  # fmt: skip
        out[str(target_seed)] = {
            "mean": float(np.mean(rates)),
            "min": float(np.min(rates)),
            "max": float(np.max(rates)),
        }
    return out


def rms_figure(curves: Mapping[str, list[list[float]]], success_mm: float, path: Path) -> Path:
    """Median (and quartiles) over trials of the contour RMS after each step, a finished trial holding its last."""
    fig = new_figure(6.0, 3.6)
    ax = fig.add_subplot(1, 1, 1)
    for name, runs in curves.items():
        length = max(len(r) for r in runs)
        grid = np.array([np.pad(r, (0, length - len(r)), mode="edge") for r in runs]) * 1e3
        q1, med, q3 = np.percentile(grid, [25, 50, 75], axis=0)
        (line,) = ax.plot(med, label=f"{name} ({len(runs)} trials)")
        ax.fill_between(np.arange(length), q1, q3, color=line.get_color(), alpha=0.15)
    ax.axhline(success_mm, color="k", lw=0.8, ls="--", label=f"success {success_mm:g} mm")
    ax.set(yscale="log", xlabel="gripper moves", ylabel="contour RMS to the target (mm)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def contours_figure(world: CableWorld, kept: list[tuple[ShapeTask, TrialResult]], path: Path) -> Path:
    """A few of the network's trials replayed (the moves are deterministic from the reset): start, every 5th shape
    and the last, over the camera's image of the target, in millimetres of the cable's plane."""
    fig = new_figure(4.2 * len(kept), 3.6)
    with world.opened() as (plant, sensor):
        camera = CableCamera(plant)
        try:
            for k, (task, result) in enumerate(kept):
                ax = fig.add_subplot(1, len(kept), k + 1)
                plant.reset(task.target_pose)
                g = camera.geometry
                lo, hi = g.to_m(np.array([0.0, g.height - 1.0])), g.to_m(np.array([g.width - 1.0, 0.0]))
                ax.imshow(camera.render(), extent=[1e3 * lo[0], 1e3 * hi[0], 1e3 * lo[1], 1e3 * hi[1]], alpha=0.35)
                plant.reset(result.poses[0])
                shapes = [sensor.read().points_m]
                for before, after in zip(result.poses[:-1], result.poses[1:]):
                    plant.command(after - before)
                    shapes.append(sensor.read().points_m)
                for j, pts in enumerate(shapes):
                    if j % 5 == 0 or j == len(shapes) - 1:
                        ax.plot(*(1e3 * pts.T), color="tab:blue", lw=0.6, alpha=0.3 + 0.7 * j / len(shapes))
                ax.plot(*(1e3 * shapes[0].T), color="tab:orange", lw=1.5, label="start")
                ax.plot(*(1e3 * task.target_points.T), "k--", lw=1.5, label="target")
                ax.set(title=f"{result.stop}, {result.steps} moves, {1e3 * result.final_rms_m:.2f} mm", xlabel="x (mm)")
                ax.title.set_fontsize(8)
                if k == 0:
                    ax.set_ylabel("z (mm)")
                    ax.legend(fontsize=7)
        finally:
            camera.close()
    fig.tight_layout()
    return save_figure(fig, path)


def camera_gif(world: CableWorld, model: TrainedModel, task: ShapeTask, path: Path) -> Path:
    """The network's trial on ``task`` run again through the camera (the moves are deterministic from the reset):
    at most 60 of its frames, evenly spaced, at half size, with the target contour and each step's contour RMS."""
    result, frames = world.filmed_trial(model, "dmsnn", task)
    return save_gif(trial_frames(frames, result.rms_m, OrthoGeometry.of(world.spec), task.target_points), path)


def report_markdown(results: Mapping[str, Any]) -> str:
    """The experiment's table, one row per object x controller x training seed x target seed."""
    protocol = results["config"]["shape_servo"]
    lines = [
        "# Shape servoing of a cable (not in the paper)",
        "",
        f"{'Quick run. ' if results['quick'] else ''}Success: contour RMS below "
        f"{protocol['success_rms_mm']:g} mm within {protocol['max_steps']} "
        "moves; median steps over the successful trials. Far targets: the pairs of the same draws whose start is at "
        f"least {protocol['far_min_rms_mm']:g} mm contour RMS from the target.",
        "",
        "| object | controller | training seed | target seed | success | median steps | median final RMS mm |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results["rows"]:
        lines.append(
            f"| {r['object']} | {r['controller']} | {r['training_seed']} | {r['target_seed']} | "
            f"{r['success_rate']:.0%} | {r['median_steps']:.0f} | {r['final_contour_rms_mm']:.2f} |"
        )
    lines += ["", "The network over training seeds (shipped cable): " + "; ".join(
        f"seed {k}: mean {v['mean']:.0%} ({v['min']:.0%}-{v['max']:.0%})"
        for k, v in results["dmsnn_over_training_seeds"].items()
    )]  # fmt: skip
    return "\n".join(lines) + "\n"
