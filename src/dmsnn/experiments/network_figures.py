"""The figures of a network that several experiments draw: the spike raster (Fig. firing) and the weight heatmaps
(Fig. weights_update: ``dmsnn demo``, ``reproduce planar2dof`` and the camera reproductions). Each experiment's own
plots sit in its module; the STDP windows (Fig. stdp) are :mod:`dmsnn.tuning.plots`'.

Every function builds a stand-alone :class:`matplotlib.figure.Figure` (no pyplot, no global
state, Agg canvas), saves it as PNG at 120 dpi atomically (:func:`dmsnn.plotting.save_figure`)
and returns the written :class:`pathlib.Path`.

Bundles are ``(name, start, stop)`` neuron index ranges with ``stop`` exclusive (like
:attr:`dmsnn.model.network.NetworkSpec.slices`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize

from ..plotting import new_figure, save_figure

__all__ = ["pretty_bundle_name", "plot_firing", "plot_weights"]

Bundles = Sequence[tuple[str, int, int]]


def pretty_bundle_name(name: str) -> str:
    """``thetadot1`` → θ̇1, ``xdot2`` → ẋ2, ``theta1_theta2_dir`` → θ1×θ2×dir (mathtext); other text unchanged."""
    symbols = {"thetadot": r"\dot\theta", "theta": r"\theta", "xdot": r"\dot x"}
    base, _, suffix = name.partition(" ")

    def part(token: str) -> str:
        m = re.fullmatch(r"(thetadot|theta|xdot)(\d+)", token)
        return f"${symbols[m.group(1)]}_{{{m.group(2)}}}$" if m else token

    tokens = base.split("_")
    if all(part(t) == t for t in tokens):
        return name
    return f"{'×'.join(part(t) for t in tokens)} {suffix}".rstrip()


def _bundle_centres(bundles: Bundles) -> tuple[list[float], list[str]]:
    centres = [0.5 * (start + stop) - 0.5 for _, start, stop in bundles]
    return centres, [pretty_bundle_name(name) for name, _, _ in bundles]


def _local_bundles(bundles: Bundles, n: int) -> list[tuple[str, int, int]]:
    """Shift bundle ranges to start at 0 when they are global indices beyond an axis of length ``n``."""
    out = [(str(name), int(a), int(b)) for name, a, b in bundles]
    if out and max(b for _, _, b in out) > n:
        off = min(a for _, a, _ in out)
        out = [(name, a - off, b - off) for name, a, b in out]
    for name, a, b in out:
        if not 0 <= a < b <= n:
            raise ValueError(f"bundle {name!r} range [{a}, {b}) does not fit an axis of {n} neurons")
    return out


def plot_firing(
    steps: np.ndarray,
    neurons: np.ndarray,
    bundles: Bundles,
    dt_ms: float,
    out: Path,
    iteration_ms: float | None = None,
) -> Path:
    """Spike raster: spike time (ms, ``steps * dt_ms``) vs global neuron index.

    ``bundles`` are ``(name, start, stop)`` global index ranges; bundle borders are drawn as
    horizontal lines and names label their centres. ``iteration_ms``, if given, draws a
    vertical line at every iteration boundary (ms).
    """
    steps = np.asarray(steps).ravel()
    neurons = np.asarray(neurons).ravel()
    if steps.shape != neurons.shape:
        raise ValueError(f"steps {steps.shape} and neurons {neurons.shape} must have the same length")
    t = steps.astype(float) * float(dt_ms)
    n_total = max([int(b) for _, _, b in bundles] + ([int(neurons.max()) + 1] if neurons.size else [1]))
    t_end = float(t.max()) + dt_ms if t.size else 1.0
    fig = new_figure(8.0, max(3.5, min(10.0, 0.45 * len(bundles) + 2.5)))
    ax: Axes = fig.add_subplot(1, 1, 1)
    ax.scatter(t, neurons, s=1.5, marker=".", c="black", linewidths=0, rasterized=True)
    borders = sorted({int(a) for _, a, _ in bundles} | {int(b) for _, _, b in bundles})
    for y in borders:
        ax.axhline(y - 0.5, color="tab:blue", linewidth=0.6, alpha=0.8)
    if iteration_ms is not None and iteration_ms > 0:
        n_it = int(math.floor(t_end / iteration_ms))
        if n_it <= 400:
            for k in range(1, n_it + 1):
                ax.axvline(k * iteration_ms, color="gray", linewidth=0.5, linestyle=":", alpha=0.8)
    centres, names = _bundle_centres(bundles)
    ax.set_yticks(centres)
    ax.set_yticklabels(names)
    ax.set_ylim(-0.5, n_total - 0.5)
    ax.set_xlim(0.0, t_end)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("neuron bundle")
    ax.set_title(f"spike raster ({steps.size} spikes, {n_total} neurons)")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_weights(
    snapshots: Sequence[tuple[int, np.ndarray]],
    input_bundles: Bundles,
    output_bundles: Bundles,
    out: Path,
    vmin: float = 0.0,
    vmax: float | None = None,
) -> Path:
    """Heatmaps of excitatory weights W (n_inputs, n_outputs), one panel per snapshot.

    Each panel is one heatmap (x = input/sensory neurons grouped by ``input_bundles``,
    y = output/motor neurons grouped by ``output_bundles``) with white separators, so every
    block is one (input bundle, output bundle) pair. Colormap "viridis" (perceptually uniform),
    one scale for all panels from ``vmin`` to ``vmax`` (default: max over all snapshots), stated
    on the colour bar; each panel's title gives its own maximum. Bundle ranges may be local to W or
    global (outputs after inputs); global output ranges are shifted to start at 0.
    """
    if not snapshots:
        raise ValueError("plot_weights needs at least one (iteration, W) snapshot")
    mats = [np.asarray(w, dtype=float) for _, w in snapshots]
    shape = mats[0].shape
    if any(m.ndim != 2 or m.shape != shape for m in mats):
        raise ValueError(f"all weight matrices must be 2-D with the same shape, got {[m.shape for m in mats]}")
    n_in, n_out = shape
    ins = _local_bundles(input_bundles, n_in)
    outs = _local_bundles(output_bundles, n_out)
    if vmax is None:
        finite = [float(np.nanmax(m)) for m in mats if np.isfinite(m).any()]
        vmax = max(finite) if finite else 1.0
    if not vmax > vmin:
        vmax = vmin + 1.0
    norm = Normalize(vmin=vmin, vmax=vmax)
    n = len(mats)
    aspect_ratio = n_out / max(n_in, 1)
    panel_w = 4.2
    panel_h = float(np.clip(panel_w * aspect_ratio, 2.0, 6.0))
    fig = new_figure(panel_w * n + 1.2, panel_h + 1.3)
    axes = fig.subplots(1, n, squeeze=False)[0]
    im = None
    for ax, (iteration, _), w in zip(axes, snapshots, mats):
        im = ax.imshow(
            w.T,
            cmap="viridis",
            norm=norm,
            origin="lower",
            aspect="auto",
            interpolation="nearest",
            extent=(-0.5, n_in - 0.5, -0.5, n_out - 0.5),
        )
        for _, a, _b in ins[1:]:
            ax.axvline(a - 0.5, color="white", linewidth=1.2)
        for _, a, _b in outs[1:]:
            ax.axhline(a - 0.5, color="white", linewidth=1.2)
        xc, xn = _bundle_centres(ins)
        yc, yn = _bundle_centres(outs)
        ax.set_xticks(xc)
        ax.set_xticklabels(xn, rotation=45 if len(xn) > 4 else 0, ha="right" if len(xn) > 4 else "center")
        ax.set_yticks(yc)
        ax.set_yticklabels(yn)
        ax.set_title(f"iteration {int(iteration)} (max {np.nanmax(w) if np.isfinite(w).any() else float('nan'):.2f})")
        ax.set_xlabel("sensory (input) bundle")
    axes[0].set_ylabel("motor (output) bundle")
    fig.tight_layout(rect=(0.0, 0.0, 0.92, 1.0))
    cax = fig.add_axes((0.93, 0.15, 0.015, 0.7))
    cb = fig.colorbar(im, cax=cax)
    cb.set_label(f"excitatory weight, {vmin:g} to {vmax:g} (model current units)")
    return save_figure(fig, out)
