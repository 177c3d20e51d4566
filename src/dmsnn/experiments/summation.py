"""``dmsnn reproduce summation``: paper §III-A, separate (1-D) vs joint (2-D) encoding of n1 + n2.

Layout (a): input bundles n1 and n2 (N neurons each) → output bundle n_sum (N).
Layout (b): one input bundle over (n1, n2) with N^2 neurons whose activation is the product
of the two Gaussians → n_sum. Both are trained by the same STDP engine with the sum taught
to the output, then tested on held-out pairs with the teacher off and the control-time bias on.
The error is reported in percent of the n_sum range (the paper does not say of what its
7.5 % and 2 % are; the range is the choice that stays defined near n_sum = 0), and also
relative to the true sum.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from ..engine import Weights, simulator_for
from ..model import NetworkSpec
from ..model.from_config import layout_spec
from ..model.layouts import ConjunctiveLayout, Layout, SeparateLayout, Task
from ..model.layouts.base import paper_values, resolve_auto
from ..outputs import write_json, write_text
from ..plotting import new_figure, save_figure
from ..training.trainer import learn

LAYOUTS = ("1d", "2d")
# the settings both layouts resolve to the paper's values where they are "auto" (the others, "2d" to the conjunctive
# layout's: its input floor and rest snap)
PAPER_SCALE = (
    "network.stdp.s",
    "network.drive.input_current",
    "network.synapses.incoming_budget",
    "network.synapses.outgoing_budget",
)
TASK = Task(scalars=("n1", "n2"), outputs=("n_sum",))


def summation_layout(cfg: Mapping[str, Any], layout: str) -> Layout:
    """Layout (a) ``"1d"``: separate bundles; (b) ``"2d"``: one conjunctive N x N bundle; both N per axis."""
    sm, net = cfg["summation"], cfg["network"]
    n, width = sm["neurons_per_bundle"], net["tuning_width_steps"]
    if layout == "1d":
        return SeparateLayout(TASK, n, width, neurons_per_bundle=n, width_steps=width)
    if layout == "2d":
        return ConjunctiveLayout(TASK, n, width, grid=n, width_steps=width, weight_scale=1.0)
    raise ValueError(f"layout must be one of {list(LAYOUTS)}, got {layout!r}")


def summation_spec(cfg: Mapping[str, Any], layout: str) -> NetworkSpec:
    """The network of one layout (``"1d"`` separate or ``"2d"`` joint encoding). Both have the paper's plasticity
    and drive scale (:data:`PAPER_SCALE`, where "auto"): the comparison is of layouts only."""
    lo, hi = cfg["summation"]["value_range"]
    ranges = {"n1": (lo, hi), "n2": (lo, hi), "n_sum": (2 * lo, 2 * hi)}
    net = resolve_auto(cfg["network"], paper_values(), PAPER_SCALE)
    return layout_spec({**cfg, "network": net}, summation_layout(cfg, layout), ranges)


def _values(cfg: Mapping[str, Any], layout: str, pairs: np.ndarray) -> dict[str, np.ndarray]:
    return summation_layout(cfg, layout).values(pairs, None, pairs.sum(axis=1, keepdims=True))


def decode_sums(
    cfg: Mapping[str, Any], spec: NetworkSpec, weights: Weights, pairs: np.ndarray, layout: str
) -> np.ndarray:
    """Decoded n_sum for each test pair: fresh state, inputs + output bias, count after ``settle_ms``."""
    sim = simulator_for(cfg["engine"], spec, weights)
    dt, sm = spec.timing.dt_ms, cfg["summation"]
    settle, readout = int(round(sm["settle_ms"] / dt)), int(round(sm["readout_ms"] / dt))
    ext_in = spec.input_currents(summation_layout(cfg, layout).input_values(pairs, None))
    bias = spec.bias_currents()
    out_slice = spec.slices["n_sum"]
    decoded = np.empty(len(pairs))
    for k, row in enumerate(ext_in):
        sim.reset()
        raster = sim.run(np.concatenate([row, bias]), settle + readout)
        decoded[k] = spec.bundle("n_sum").decode(raster.counts(spec.n_neurons, from_step=settle)[out_slice])
    return decoded


def run_layout(cfg: Mapping[str, Any], layout: str, seed: int) -> dict[str, Any]:
    """Train one layout on seeded random pairs and test it on held-out pairs."""
    sm = cfg["summation"]
    lo, hi = sm["value_range"]
    rng = np.random.default_rng(seed)
    train_pairs = rng.uniform(lo, hi, (sm["iterations"], 2))
    test_pairs = rng.uniform(lo, hi, (sm["test_samples"], 2))
    spec = summation_spec(cfg, layout)
    t0 = time.perf_counter()
    res = learn(spec, _values(cfg, layout, train_pairs), [sm["iterations"]], engine=cfg["engine"])
    decoded = decode_sums(cfg, spec, res.sim.weights, test_pairs, layout)
    true = test_pairs.sum(axis=1)
    silent = np.isnan(decoded)
    err = np.abs(decoded - true)
    return {
        "layout": layout,
        "seed": seed,
        "n_neurons": spec.n_neurons,
        "n_input_neurons": spec.n_inputs,
        "mean_error_pct_of_range": float(100 * np.nanmean(err) / (2 * (hi - lo))) if not silent.all() else float("nan"),
        "mean_relative_error_pct": float(100 * np.nanmean(err / np.maximum(true, 1e-9)))
        if not silent.all()
        else float("nan"),
        "silent_fraction": float(silent.mean()),
        "train_ms_per_iteration": 1e3 * res.engine_s / sm["iterations"],
        "wall_s": time.perf_counter() - t0,
        "true": true,
        "decoded": decoded,
    }


def reproduce(
    cfg: Mapping[str, Any], out_dir: str | Path, quick: bool = False, progress: bool = True
) -> dict[str, Any]:
    """Both layouts on every seed; writes results.json, report.md and the decoded-vs-true scatter plot."""
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sm = dict(cfg["summation"])
    if quick:
        sm.update(iterations=1500, test_samples=40, seeds=sm["seeds"][:1])
    cfg = {**cfg, "summation": sm}
    runs = []
    for seed in sm["seeds"]:
        for layout in LAYOUTS:
            r = run_layout(cfg, layout, seed)
            runs.append(r)
            if progress:
                print(
                    f"  layout {layout} seed {seed}: {r['n_neurons']} neurons, mean error "
                    f"{r['mean_error_pct_of_range']:.2f} % of range ({r['mean_relative_error_pct']:.1f} % relative)"
                )
    by = {lay: [r for r in runs if r["layout"] == lay] for lay in LAYOUTS}
    plot_summation(
        [
            (
                f"({'a' if lay == '1d' else 'b'}) {lay}: {by[lay][0]['n_neurons']} neurons",
                by[lay][0]["true"],
                by[lay][0]["decoded"],
            )
            for lay in LAYOUTS
        ],
        out / "summation_scatter.png",
    )
    results = {
        "experiment": "summation",
        "quick": quick,
        "config": cfg,
        "mean_error_1d_pct": float(np.mean([r["mean_error_pct_of_range"] for r in by["1d"]])),
        "mean_error_2d_pct": float(np.mean([r["mean_error_pct_of_range"] for r in by["2d"]])),
        "n_neurons_1d": by["1d"][0]["n_neurons"],
        "n_neurons_2d": by["2d"][0]["n_neurons"],
        "runs": [{k: v for k, v in r.items() if k not in ("true", "decoded")} for r in runs],
        "wall_s": time.perf_counter() - t0,
    }
    write_json(out / "results.json", results)
    write_text(out / "report.md", report_markdown(results))
    return results


def report_markdown(results: Mapping[str, Any]) -> str:
    sm = results["config"]["summation"]
    lines = [
        "# Summation: layout selection (paper §III-A)",
        "",
        f"N = {sm['neurons_per_bundle']} per 1-D bundle, {sm['iterations']} training iterations, "
        f"{sm['test_samples']} held-out "
        f"test pairs per seed, seeds {sm['seeds']}. Error: mean |decoded − true| in % of the n_sum range.",
        "",
        "| layout | neurons | seed | mean error (% of range) | relative error (%) | silent |",
        "|---|---|---|---|---|---|",
    ]
    for r in results["runs"]:
        lines.append(
            f"| {r['layout']} | {r['n_neurons']} | {r['seed']} | {r['mean_error_pct_of_range']:.2f} | "
            f"{r['mean_relative_error_pct']:.1f} | {r['silent_fraction']:.0%} |"
        )
    lines += [
        "",
        f"Mean over seeds: 1-D {results['mean_error_1d_pct']:.2f} %, 2-D {results['mean_error_2d_pct']:.2f} % "
        "(paper: 7.5 % and about 2 %).",
        "",
    ]
    return "\n".join(lines)


def plot_summation(panels: Sequence[tuple[str, np.ndarray, np.ndarray]], out: Path) -> Path:
    """Decoded vs true n_sum, one panel per layout (label, true values, decoded values; NaN = silent)."""
    fig = new_figure(4.2 * len(panels), 4.2)
    for k, (label, true, decoded) in enumerate(panels, start=1):
        ax: Axes = fig.add_subplot(1, len(panels), k)
        t, d = np.asarray(true, dtype=float), np.asarray(decoded, dtype=float)
        ok = np.isfinite(d)
        ax.plot(t[ok], d[ok], ".", markersize=4, color="tab:blue", label="decoded")
        lim = [float(np.nanmin(t)), float(np.nanmax(t))]
        ax.plot(lim, lim, "--", color="gray", linewidth=1.0, label="ideal")
        ax.set_xlabel("true $n_1 + n_2$")
        ax.set_ylabel("decoded $n_{sum}$")
        ax.set_title(label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    return save_figure(fig, out)

