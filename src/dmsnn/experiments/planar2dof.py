"""``dmsnn reproduce planar2dof``: paper §III-B, Figs. err_trials, err_std, firing, weights_update, stdp, servo_2d."""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..config import validate
from ..engine import SpikeMonitor
from ..execution import Executor, using
from ..model.trained import TrainedModel
from ..modelio import save_model, write_json, write_text
from ..training.trainer import train
from ..worlds import servo_report
from . import figures
from .evaluate import servo_2d_figure

FIRING_ITERATIONS = 6  # training iterations the firing figure shows
METRICS = ("success_rate", "e_mean_mm", "sigma_servoing_mm", "direction_error_deg", "xi", "median_steps")


def _with(cfg: Mapping[str, Any], **changes: Any) -> dict[str, Any]:
    """Copy of ``cfg`` with dotted keys changed, validated."""
    out = copy.deepcopy(dict(cfg))
    for dotted, value in changes.items():
        node = out
        *parents, last = dotted.split("__")
        for p in parents:
            node = node[p]
        node[last] = value
    return validate(out)


def quick_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A reduced protocol for smoke runs and tests: 600 iterations, 5 targets x 1, two b values, one seed."""
    return _with(
        cfg,
        training__iterations=600,
        training__checkpoint_every=300,
        servo__targets=5,
        servo__repeats=1,
        reproduce__output_b=[0.15, 0.2],
        reproduce__seeds=[cfg["reproduce"]["seeds"][0]],
        reproduce__extra_iterations=300,
    )


def _run(task: tuple[dict[str, Any], float, int]) -> dict[str, Any]:
    """Train one (layout, b, seed) network and evaluate every checkpoint (runs in a worker process)."""
    cfg, b, seed = task
    checkpoints: list[dict[str, Any]] = []

    def evaluate(iteration: int, model: TrainedModel) -> None:
        s = servo_report(model).summary()
        checkpoints.append(
            {
                "iteration": iteration,
                **{k: s[k] for k in METRICS},
                "per_target": s["per_target"],
                "final_error_mm": s["final_error_mm"],
            }
        )

    timing = cfg["network"]["timing"]
    monitor = SpikeMonitor(until_step=FIRING_ITERATIONS * round(timing["iteration_ms"] / timing["dt_ms"]))
    run = train(cfg, on_checkpoint=evaluate, monitor=monitor, keep_checkpoints=True)
    return {
        "layout": cfg["network"]["layout"],
        "n_neurons": run.model.spec.n_neurons,
        "output_b": b,
        "seed": seed,
        "iterations": cfg["training"]["iterations"],
        "checkpoints": checkpoints,
        "train_ms_per_iteration": run.ms_per_iteration,
        "model": run.model,
        "raster": run.raster,
        "snapshots": [(it, w.exc) for it, w in run.checkpoints],
        "config": cfg,
    }


def _tasks(cfg: Mapping[str, Any]) -> list[tuple[dict[str, Any], float, int]]:
    rep = cfg["reproduce"]
    default_b = cfg["network"]["output_neuron"]["b"]
    tasks = []
    for b in rep["output_b"]:
        for seed in rep["seeds"] if b == default_b else rep["seeds"][:1]:
            extra = rep["extra_iterations"] if b == default_b else 0
            neuron = {**cfg["network"]["output_neuron"], "b": b}
            tasks.append(
                (
                    _with(
                        cfg,
                        network__output_neuron=neuron,
                        training__seed=seed,
                        training__iterations=cfg["training"]["iterations"] + extra,
                    ),
                    b,
                    seed,
                )
            )
    for layout in (
        name for name in rep["extra_layouts"] if name != cfg["network"]["layout"]
    ):  # evaluated at 2 checkpoints
        for seed in rep["seeds"]:
            tasks.append(
                (
                    _with(
                        cfg,
                        network__layout=layout,
                        training__seed=seed,
                        training__checkpoint_every=cfg["training"]["iterations"],
                        training__iterations=cfg["training"]["iterations"] + rep["extra_iterations"],
                    ),
                    default_b,
                    seed,
                )
            )
    return tasks


def _bundle_rows(spec: Any, role: str) -> list[tuple[str, int, int]]:
    offset = 0 if role == "input" else spec.n_inputs
    return [
        (b.name, spec.slices[b.name].start - offset, spec.slices[b.name].stop - offset)
        for b in (spec.inputs if role == "input" else spec.outputs)
    ]


def reproduce(
    cfg: Mapping[str, Any],
    out_dir: str | Path,
    quick: bool = False,
    progress: bool = True,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Run the whole §III-B reproduction; write results.json, report.md, figures and the final model to ``out_dir``.

    The training runs (seeds x b values x layouts) are tasks of ``executor`` (default: an embedded
    cluster of 2 worker processes)."""
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = quick_config(cfg) if quick else validate(cfg)
    tasks = _tasks(cfg)
    if progress:
        print(
            f"planar2dof: {len(tasks)} training runs, checkpoints every "
            f"{cfg['training']['checkpoint_every']} iterations"
        )
    with using(executor, workers=2) as ex:
        runs = []
        for r in ex.map(_run, tasks):
            runs.append(r)
            if progress:
                last = r["checkpoints"][-1]
                print(
                    f"  {r['layout']} b={r['output_b']} seed={r['seed']}: {r['iterations']} it, success "
                    f"{last['success_rate']:.0%},"
                    f" e_mean {last['e_mean_mm']:.1f} mm"
                )
    default_b = cfg["network"]["output_neuron"]["b"]
    main = next(r for r in runs if r["output_b"] == default_b and r["layout"] == cfg["network"]["layout"])
    model = main["model"]
    baselines = {k: servo_report(model, k).summary() for k in ("pinv", "linear")}
    save_model(model, out / "model.npz")
    _figures(cfg, out, runs, main, model)
    results = {
        "experiment": "planar2dof",
        "quick": quick,
        "config": cfg,
        "runs": [{k: v for k, v in r.items() if k not in ("model", "raster", "snapshots", "config")} for r in runs],
        "baselines": {k: {m: v[m] for m in (*METRICS, "final_error_mm", "n_trials")} for k, v in baselines.items()},
        "timing": {
            "train_ms_per_iteration": float(np.mean([r["train_ms_per_iteration"] for r in runs])),
            "wall_s": time.perf_counter() - t0,
        },
    }
    write_json(out / "results.json", results)
    write_text(out / "report.md", report_markdown(results))
    return results


def _figures(
    cfg: Mapping[str, Any], out: Path, runs: list[dict[str, Any]], main: dict[str, Any], model: TrainedModel
) -> None:
    styles = {0.15: "-", 0.1: ":", 0.2: "--"}
    series = [
        {
            "label": f"b = {r['output_b']}",
            "iterations": [c["iteration"] for c in r["checkpoints"]],
            "success_rate": [c["success_rate"] for c in r["checkpoints"]],
            "e_mean_mm": [c["e_mean_mm"] for c in r["checkpoints"]],
            "linestyle": styles.get(r["output_b"], "-."),
        }
        for r in runs
        if r["seed"] == main["seed"] and r["layout"] == main["layout"]
    ]
    figures.plot_err_trials(series, out / "err_trials.png")
    cps = main["checkpoints"]
    picks = [cps[0], next((c for c in cps if c["iteration"] == cfg["training"]["iterations"]), cps[-1])]
    figures.plot_err_std(
        [{"label": f"iteration {c['iteration']}", "targets": c["per_target"]} for c in picks], out / "err_std.png"
    )
    spec, raster = model.spec, main["raster"]  # the main run's first iterations, recorded while it trained
    rows = [(b.name, spec.slices[b.name].start, spec.slices[b.name].stop) for b in spec.inputs + spec.outputs]
    figures.plot_firing(
        raster.steps, raster.neurons, rows, spec.timing.dt_ms, out / "firing.png", iteration_ms=spec.timing.iteration_ms
    )
    snaps = dict(main["snapshots"])
    first, final = min(snaps), cfg["training"]["iterations"]
    final = final if final in snaps else max(snaps)
    figures.plot_weights(
        [(first, snaps[first]), (final, snaps[final])],
        _bundle_rows(spec, "input"),
        _bundle_rows(spec, "output"),
        out / "weights_update.png",
        vmax=cfg["network"]["synapses"]["c_e"],
    )
    figures.plot_stdp_windows(asdict(spec.stdp), out / "stdp.png")  # the rule it trained with ("auto" resolved)
    layouts = [(f"{main['layout']} layout ({main['n_neurons']} neurons)", model)] + [
        (f"{r['layout']} layout ({r['n_neurons']} neurons)", r["model"])
        for r in runs
        if r["layout"] != main["layout"] and r["seed"] == main["seed"]
    ]
    servo_2d_figure(layouts, out / "servo_2d.png")


def _fmt(x: Any, spec: str = ".1f") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def report_markdown(results: Mapping[str, Any]) -> str:
    """The report table: DMSNN rows per (b, seed, iteration) beside the pinv and linear-map baselines."""
    cfg = results["config"]
    lines = [
        "# planar2dof reproduction (paper §III-B)",
        "",
        f"Arm: links {cfg['robot']['link_lengths_m']} m, joint ranges {cfg['robot']['joint_ranges_deg']} deg; "
        f"{cfg['servo']['targets']} targets x {cfg['servo']['repeats']} repeats (servo seed {cfg['servo']['seed']}); "
        f"success = final error < {cfg['servo']['success_mm']} mm. e_mean/sigma: Algorithm 2 over successful trials.",
        "",
        "| controller | layout | neurons | b | seed | iterations | success | e_mean (mm) | sigma (mm) | "
        "direction error (deg) | xi |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    train_it = cfg["training"]["iterations"]
    for r in results["runs"]:
        for c in r["checkpoints"]:
            if c["iteration"] in (train_it, r["iterations"]):
                lines.append(
                    f"| DMSNN | {r['layout']} | {r['n_neurons']} | {r['output_b']} | {r['seed']} | "
                    f"{c['iteration']} | {c['success_rate']:.0%} | "
                    f"{_fmt(c['e_mean_mm'])} | {_fmt(c['sigma_servoing_mm'])} | "
                    f"{_fmt(c['direction_error_deg'])} | {_fmt(c['xi'], '.3f')} |"
                )
    for name, label in (("pinv", "pinv(J) (analytic)"), ("linear", "linear map (least squares)")):
        b = results["baselines"][name]
        lines.append(
            f"| {label} | – | – | – | – | – | {b['success_rate']:.0%} | {_fmt(b['e_mean_mm'])} | "
            f"{_fmt(b['sigma_servoing_mm'])} | "
            f"{_fmt(b['direction_error_deg'])} | {_fmt(b['xi'], '.3f')} |"
        )
    t = results["timing"]
    lines += [
        "",
        f"Training: {t['train_ms_per_iteration']:.3f} ms per 80 ms iteration (engine time); wall time "
        f"{t['wall_s']:.0f} s.",
        "",
        "Figures: err_trials.png, err_std.png, firing.png, weights_update.png, stdp.png, servo_2d.png.",
        "",
    ]
    return "\n".join(lines)
