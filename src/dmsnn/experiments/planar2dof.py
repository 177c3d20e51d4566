"""``dmsnn reproduce planar2dof``: paper §III-B, Figs. err_trials, err_std, firing, weights_update, stdp, servo_2d."""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from ..config import validate
from ..engine import SpikeMonitor
from ..executor import Executor, using
from ..modelio import save_model
from ..outputs import write_json, write_text
from ..plotting import LINESTYLES, new_figure, save_figure
from ..settings_tree import load_settings
from ..trained import TrainedModel
from ..training.trainer import train
from ..tuning.plots import plot_stdp_windows
from ..worlds import servo_report
from .evaluate import servo_2d_figure
from .network_figures import plot_firing, plot_weights

SUCCESS_THRESHOLD = 0.8  # e_mean is only drawn where >= 80 % of trials succeeded (paper Fig. err)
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
    run = train(load_settings(cfg), on_checkpoint=evaluate, monitor=monitor, keep_checkpoints=True)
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
    plot_err_trials(series, out / "err_trials.png")
    cps = main["checkpoints"]
    picks = [cps[0], next((c for c in cps if c["iteration"] == cfg["training"]["iterations"]), cps[-1])]
    plot_err_std(
        [{"label": f"iteration {c['iteration']}", "targets": c["per_target"]} for c in picks], out / "err_std.png"
    )
    spec, raster = model.spec, main["raster"]  # the main run's first iterations, recorded while it trained
    rows = [(b.name, spec.slices[b.name].start, spec.slices[b.name].stop) for b in spec.inputs + spec.outputs]
    plot_firing(
        raster.steps, raster.neurons, rows, spec.timing.dt_ms, out / "firing.png", iteration_ms=spec.timing.iteration_ms
    )
    snaps = dict(main["snapshots"])
    first, final = min(snaps), cfg["training"]["iterations"]
    final = final if final in snaps else max(snaps)
    plot_weights(
        [(first, snaps[first]), (final, snaps[final])],
        _bundle_rows(spec, "input"),
        _bundle_rows(spec, "output"),
        out / "weights_update.png",
        vmax=cfg["network"]["synapses"]["c_e"],
    )
    plot_stdp_windows(asdict(spec.stdp), out / "stdp.png")  # the rule it trained with ("auto" resolved)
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


def _sort_key(key: str) -> tuple[int, float | str]:
    try:
        return (0, float(key))
    except ValueError:
        return (1, key)


def plot_err_trials(series: Sequence[Mapping[str, Any]], out: Path) -> Path:
    """Successful trials (%, black, left axis) and mean error (mm, red, right axis) vs training iteration.

    Each series: ``label``, ``iterations`` (training iterations), ``success_rate`` (0..1),
    ``e_mean_mm`` (mm, NaN allowed), optional ``linestyle``. The error is drawn only where
    ``success_rate >= 0.8``.
    """
    fig = new_figure(6.4, 4.0)
    ax: Axes = fig.add_subplot(1, 1, 1)
    ax_err: Axes = ax.twinx()
    handles: list[Line2D] = []
    any_err = False
    for i, s in enumerate(series):
        ls = s.get("linestyle") or LINESTYLES[i % len(LINESTYLES)]
        it = np.asarray(s["iterations"], dtype=float)
        rate = np.asarray(s["success_rate"], dtype=float)
        err = np.asarray(s.get("e_mean_mm", [math.nan] * len(it)), dtype=float)
        if not (len(it) == len(rate) == len(err)):
            raise ValueError(f"series {s.get('label')!r}: iterations, success_rate, e_mean_mm lengths differ")
        (h,) = ax.plot(
            it,
            100.0 * rate,
            color="black",
            linestyle=ls,
            marker="o",
            markersize=3,
            label=f"successful trials, {s['label']}",
        )
        handles.append(h)
        with np.errstate(invalid="ignore"):
            shown = np.where(rate >= SUCCESS_THRESHOLD, err, np.nan)
        if np.isfinite(shown).any():
            any_err = True
            (he,) = ax_err.plot(
                it, shown, color="red", linestyle=ls, marker="s", markersize=3, label=f"mean error, {s['label']}"
            )
            handles.append(he)
    ax.set_xlabel("training iteration")
    ax.set_ylabel("successful trials (%)")
    ax.set_ylim(-2.0, 102.0)
    ax.grid(True, alpha=0.3)
    ax_err.set_ylabel(r"mean error $e_{mean}$ (mm)", color="red")
    ax_err.tick_params(axis="y", colors="red")
    ax_err.spines["right"].set_color("red")
    if not any_err:
        ax_err.set_ylim(0.0, 1.0)
    else:
        ax_err.set_ylim(bottom=0.0)
    if handles:
        ax.legend(handles=handles, loc="best", fontsize="small", framealpha=0.85)
    ax.set_title(f"control phase vs training (error shown where success \u2265 {SUCCESS_THRESHOLD:.0%})")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_err_std(per_target: Sequence[Mapping[str, Any]], out: Path) -> Path:
    """Mean error ± standard deviation (mm) per target index, one offset series per label.

    Each entry: ``label`` and ``targets`` = {target index (str): {"e_mean_mm", "sigma_mm", "n"}};
    ``n`` is the number of successful trials used (targets with n = 0 or NaN error are skipped).
    """
    keys = sorted({str(k) for entry in per_target for k in entry["targets"]}, key=_sort_key)
    pos = {k: i for i, k in enumerate(keys)}
    fig = new_figure(max(6.4, 0.35 * len(keys) + 2.0), 4.0)
    ax: Axes = fig.add_subplot(1, 1, 1)
    n_series = max(len(per_target), 1)
    width = 0.6
    markers = ("o", "s", "^", "D", "v", "P")
    for j, entry in enumerate(per_target):
        offset = (j - (n_series - 1) / 2.0) * (width / n_series) if n_series > 1 else 0.0
        xs, ys, es = [], [], []
        for k, stats in entry["targets"].items():
            mean = float(stats.get("e_mean_mm", math.nan))
            sig = float(stats.get("sigma_mm", 0.0))
            if int(stats.get("n", 1)) <= 0 or not math.isfinite(mean):
                continue
            xs.append(pos[str(k)] + offset)
            ys.append(mean)
            es.append(sig if math.isfinite(sig) else 0.0)
        ax.errorbar(
            xs,
            ys,
            yerr=es,
            fmt=markers[j % len(markers)],
            markersize=4,
            capsize=3,
            linewidth=1.0,
            label=str(entry["label"]),
        )
    ax.set_xticks(range(len(keys)))
    ax.set_xticklabels(keys, fontsize="small" if len(keys) > 20 else None)
    ax.set_xlim(-0.7, max(len(keys) - 0.3, 0.7))
    ax.set_xlabel("target index")
    ax.set_ylabel(r"error $e_{mean} \pm \sigma$ (mm)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, axis="y", alpha=0.3)
    if per_target:
        ax.legend(loc="best", fontsize="small")
    ax.set_title("per-target error (unsuccessful trials discarded)")
    fig.tight_layout()
    return save_figure(fig, out)

