"""Paper figures (err_trials, err_std, firing, weights_update, stdp, servo_2d).

Every function builds a stand-alone :class:`matplotlib.figure.Figure` (no pyplot, no global
state, Agg canvas), saves it as PNG at 120 dpi atomically (temp file in the target directory,
then :func:`os.replace`) and returns the written :class:`pathlib.Path`.

Bundles are ``(name, start, stop)`` neuron index ranges with ``stop`` exclusive (like
:attr:`dmsnn.model.network.NetworkSpec.slices`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D
from PIL import Image

from ..model.stdp import StdpRule
from ..modelio import atomic_write
from ..plotting import new_figure, save_figure

__all__ = [
    "plot_err_trials",
    "plot_err_std",
    "plot_firing",
    "plot_weights",
    "plot_stdp",
    "plot_servo_2d",
    "plot_sweep",
]

SUCCESS_THRESHOLD = 0.8  # e_mean is only drawn where >= 80 % of trials succeeded (paper Fig. err)
_LINESTYLES = ("-", ":", "--", "-.")

Bundles = Sequence[tuple[str, int, int]]


# ---------------------------------------------------------------- helpers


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


def _sort_key(key: str) -> tuple[int, float | str]:
    try:
        return (0, float(key))
    except ValueError:
        return (1, key)


# ---------------------------------------------------------------- Fig. err_trials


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
        ls = s.get("linestyle") or _LINESTYLES[i % len(_LINESTYLES)]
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


# ---------------------------------------------------------------- Fig. err_std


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


# ---------------------------------------------------------------- Fig. firing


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


# ---------------------------------------------------------------- Fig. weights_update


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


# ---------------------------------------------------------------- Fig. stdp


def plot_stdp(
    symmetric: Sequence[tuple[str, Callable[[np.ndarray], np.ndarray]]],
    antisymmetric: Sequence[tuple[str, Callable[[np.ndarray], np.ndarray]]],
    window_ms: float,
    out: Path,
) -> Path:
    """(a) antisymmetric and (b) symmetric STDP windows dw(dt) on dt in [-window_ms, window_ms] (ms).

    Each curve is ``(label, f)`` with ``f`` mapping an array of dt = t_post - t_pre (ms) to
    weight changes dw (same shape; scalar-only callables are vectorised).
    """
    dt = np.linspace(-float(window_ms), float(window_ms), 601)
    fig = new_figure(10.0, 4.0)
    ax_a, ax_b = fig.subplots(1, 2)
    for ax, curves, title in (
        (ax_a, antisymmetric, "(a) antisymmetric STDP"),
        (ax_b, symmetric, "(b) symmetric STDP"),
    ):
        for label, f in curves:
            try:
                dw = np.asarray(f(dt), dtype=float)
                if dw.shape != dt.shape:
                    dw = np.broadcast_to(dw, dt.shape)
            except (TypeError, ValueError):
                dw = np.array([float(f(x)) for x in dt])
            ax.plot(dt, dw, linewidth=1.4, label=str(label))
        ax.axhline(0.0, color="black", linewidth=0.7)
        ax.axvline(0.0, color="gray", linewidth=0.5, linestyle=":")
        ax.set_xlim(dt[0], dt[-1])
        ax.set_xlabel(r"$\Delta t = t_{post} - t_{pre}$ (ms)")
        ax.set_ylabel(r"weight change $\Delta w$")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        if curves:
            ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return save_figure(fig, out)


# ---------------------------------------------------------------- Fig. servo_2d


def plot_servo_2d(
    path: np.ndarray,
    target: np.ndarray,
    v_desired: np.ndarray,
    v_achieved: np.ndarray,
    out: Path,
    arm_points: np.ndarray | None = None,
    label: str = "end-effector path",
    others: Sequence[tuple[str, np.ndarray]] = (),
) -> Path:
    """Planar servoing: end-effector path (input m, drawn in mm) from x_i to target x_d.

    ``path`` (k, 2) m, ``target`` (2,) m, ``v_desired``/``v_achieved`` (k-1, 2) velocities
    (any unit; only directions are drawn, as fixed-length arrows every ~15th step).
    ``arm_points`` (j, 2) m: joint positions base..end-effector, drawn as links at the start.
    ``others``: (label, path (k, 2) m) of further runs to the same target, drawn without arrows.
    """
    p = np.asarray(path, dtype=float).reshape(-1, 2) * 1e3
    xd = np.asarray(target, dtype=float).reshape(2) * 1e3
    vd = np.asarray(v_desired, dtype=float).reshape(-1, 2)
    va = np.asarray(v_achieved, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        raise ValueError("path must hold at least one point")
    fig = new_figure(6.0, 6.0)
    ax: Axes = fig.add_subplot(1, 1, 1)
    if arm_points is not None:
        arm = np.asarray(arm_points, dtype=float).reshape(-1, 2) * 1e3
        ax.plot(
            arm[:, 0],
            arm[:, 1],
            "-o",
            color="0.45",
            linewidth=3.0,
            markersize=5,
            markerfacecolor="white",
            label="arm at start",
            zorder=1,
        )
    xi = p[0]
    ax.plot([xi[0], xd[0]], [xi[1], xd[1]], "--", color="gray", linewidth=1.0, label=r"straight line $x_i \to x_d$")
    ax.plot(p[:, 0], p[:, 1], "-", color="black", linewidth=1.5, label=label, zorder=3)
    extra = [np.asarray(q, dtype=float).reshape(-1, 2) * 1e3 for _, q in others]
    for (name, _), q, colour in zip(others, extra, ("tab:purple", "tab:brown", "tab:olive")):
        ax.plot(q[:, 0], q[:, 1], "-", color=colour, linewidth=1.5, label=name, zorder=3)
    ax.plot(*xi, "o", color="tab:green", markersize=8, label=r"start $x_i$", zorder=4)
    ax.plot(*xd, "*", color="tab:red", markersize=13, label=r"target $x_d$", zorder=6)  # above the arrows
    ax.annotate(r"$x_i$", xi, textcoords="offset points", xytext=(6, -12))
    ax.annotate(r"$x_d$", xd, textcoords="offset points", xytext=(6, 6))

    pts = np.vstack([p, xd[None, :]] + extra + ([arm] if arm_points is not None else []))
    span = float(np.ptp(pts, axis=0).max()) if len(pts) > 1 else 1.0
    arrow_len = 0.06 * (span if span > 0 else 1.0)  # mm
    k = min(len(vd), len(va), max(len(p) - 1, 0))
    if k > 0:
        stride = 15 if k > 15 else max(1, k // 4 or 1)
        idx = np.arange(0, k, stride)

        def unit(v: np.ndarray) -> np.ndarray:
            nrm = np.linalg.norm(v, axis=1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                u = np.where(nrm > 0, v / nrm, 0.0)
            return np.nan_to_num(u) * arrow_len

        for v, colour, lab in (
            (vd, "tab:blue", r"$\vec v_d$ desired (direction only)"),
            (va, "tab:orange", r"$\vec v_{est}$ achieved (direction only)"),
        ):
            u = unit(v[idx])
            ax.quiver(
                p[idx, 0],
                p[idx, 1],
                u[:, 0],
                u[:, 1],
                color=colour,
                angles="xy",
                scale_units="xy",
                scale=1.0,
                width=0.005,
                label=lab,
                zorder=5,
            )
    pad = 0.08 * (span if span > 0 else 1.0) + arrow_len  # keep markers and arrows inside the frame
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small", framealpha=0.85)
    err = float(np.linalg.norm(p[-1] - xd))
    ax.set_title(f"planar servoing, {label}: final error {err:.2f} mm")
    fig.tight_layout()
    return save_figure(fig, out)


# ---------------------------------------------------------------- summation (paper §III-A)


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


def plot_stdp_windows(stdp: Mapping[str, Any], out: Path) -> Path:
    """Fig. stdp from a ``[network.stdp]`` config table: symmetric windows for several tau2 (and the
    printed exp(+|dt|/tau2) form), antisymmetric windows for several S_a/S_b."""
    s = stdp["s"]
    sym = [
        (f"tau2 = {t:g} ms", StdpRule(kind="symmetric", s=s, tau1_ms=stdp["tau1_ms"], tau2_ms=t))
        for t in (10.0, 18.0, 30.0)
    ]
    sym.append(
        ("tau2 = 18 ms, printed exp(+|dt|/tau2)", StdpRule(kind="symmetric", s=s, tau2_ms=18.0, decay_sign="printed"))
    )
    asym = [
        (f"S_a = {a:g}, S_b = {b:g}", StdpRule(kind="antisymmetric", s_a=a, s_b=b))
        for a, b in ((s, s), (s / 2, s), (s, s / 2))
    ]
    return plot_stdp(sym, asym, stdp["window_ms"], out)


# ---------------------------------------------------------------- UR3 (paper §IV)


def plot_babbling(positions: np.ndarray, out: Path) -> Path:
    """Fig. train_3dof/4dof: the marker's filtered camera-frame path during babbling (m)."""
    p = np.asarray(positions, dtype=float)
    fig = new_figure(6.0, 5.0)
    if p.shape[1] == 3:
        ax = fig.add_subplot(1, 1, 1, projection="3d")
        ax.plot(p[:, 0], p[:, 1], p[:, 2], linewidth=0.6)
        ax.set_zlabel("x3 (depth, m)")
    else:
        ax = fig.add_subplot(1, 1, 1)
        ax.plot(p[:, 0], p[:, 1], linewidth=0.6)
        ax.invert_yaxis()
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x1 (m, camera frame)")
    ax.set_ylabel("x2 (m, camera frame)")
    ax.set_title(f"motor babbling seen by the camera ({len(p)} samples)")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_velocity_comparison(
    times_s: np.ndarray, camera: np.ndarray, encoder: np.ndarray, out: Path, window_s: float = 12.0
) -> Path:
    """Fig. filter_3dof/4dof: camera velocity (filtered) against the velocity implied by the encoders (m/s)."""
    t = np.asarray(times_s, float)
    sel = t <= t[0] + window_s
    dims = camera.shape[1]
    fig = new_figure(7.0, 1.9 * dims + 0.6)
    for k in range(dims):
        ax: Axes = fig.add_subplot(dims, 1, k + 1)
        ax.plot(t[sel], camera[sel, k], label="camera (filtered)", linewidth=1.0)
        ax.plot(t[sel], encoder[sel, k], "--", label="encoders x J", linewidth=1.0)
        ax.set_ylabel(f"dx{k + 1}/dt (m/s)")
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(loc="upper right", fontsize="small")
    ax.set_xlabel("time (s)")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_error_traces(
    traces: Mapping[str, Sequence[tuple[np.ndarray, np.ndarray]]], success_px: float, out: Path
) -> Path:
    """Figs. 3dof/4dof_servoing: image error norm (px) against time for every servo run, one panel per controller."""
    fig = new_figure(5.0 * len(traces), 3.8)
    for k, (name, runs) in enumerate(traces.items(), start=1):
        ax: Axes = fig.add_subplot(1, len(traces), k)
        for t, e in runs:
            ax.plot(t, e, linewidth=0.8)
        ax.axhline(success_px, color="gray", linestyle=":", label=f"{success_px:g} px")
        ax.set_yscale("log")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(r"$\|e_x\|$ (px)")
        ax.set_title(f"{name}: {len(runs)} runs")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    return save_figure(fig, out)


def mark_target(
    rgb: np.ndarray, target_px: tuple[float, float], colour: tuple[int, int, int] = (230, 30, 30)
) -> np.ndarray:
    """A copy of an RGB frame with a cross at the target pixel (for the servo GIF)."""
    out = np.ascontiguousarray(rgb).copy()
    cv2.drawMarker(out, (int(round(target_px[0])), int(round(target_px[1]))), colour, cv2.MARKER_CROSS, 18, 2)
    return out


def write_gif(frames: Sequence[np.ndarray], out: Path, fps: int = 15, scale: float = 0.5) -> Path:
    """An animated GIF of RGB frames (uint8, H x W x 3), downscaled by ``scale``, written atomically."""
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    if scale != 1.0:
        images = [im.resize((max(1, int(im.width * scale)), max(1, int(im.height * scale)))) for im in images]
    duration_ms = int(1000 / max(fps, 1))
    return atomic_write(
        out,
        lambda fh: images[0].save(
            fh, format="GIF", save_all=True, append_images=images[1:], duration=duration_ms, loop=0
        ),
    )


# ---------------------------------------------------------------- dmsnn sweep


def plot_sweep(
    key: str,
    values: Sequence[str],
    panels: Sequence[tuple[str, Mapping[str, tuple[np.ndarray, np.ndarray]]]],
    out: Path,
) -> Path:
    """Each metric against grid ``key``: one small panel per metric, mean ± sd over seeds.

    ``values``: the key's grid values as text, in grid order (numbers give a numeric axis, anything
    else a categorical one). ``panels``: (metric name, {series label: (means, sds)}) with arrays
    aligned with ``values``; a series is one combination of the other grid keys ("" when there
    are none). NaN means are left out.
    """
    try:
        x = np.array([float(v) for v in values])
        ticks = None
    except ValueError:
        x, ticks = np.arange(len(values), dtype=float), list(values)
    cols = min(3, max(1, len(panels)))
    rows = max(1, math.ceil(len(panels) / cols))
    fig = new_figure(3.2 * cols, 2.5 * rows)
    for i, (metric, series) in enumerate(panels):
        ax: Axes = fig.add_subplot(rows, cols, i + 1)
        for k, (label, (mean, sd)) in enumerate(series.items()):
            mean, sd = np.asarray(mean, dtype=float), np.asarray(sd, dtype=float)
            ok = np.isfinite(mean)
            ax.errorbar(
                x[ok],
                mean[ok],
                yerr=np.nan_to_num(sd[ok]),
                marker="o",
                markersize=3,
                capsize=3,
                linestyle=_LINESTYLES[k % len(_LINESTYLES)],
                label=label or None,
            )
        ax.set_title(metric, fontsize="small")
        ax.set_xlabel(key, fontsize="small")
        ax.tick_params(labelsize="x-small")
        if ticks is not None:
            ax.set_xticks(x, ticks)
        ax.grid(True, alpha=0.3)
        if i == 0 and any(series):
            ax.legend(fontsize="x-small")
    fig.suptitle(f"mean ± sd over seeds against {key}", fontsize="small")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_adaptation(
    cases: Mapping[str, Mapping[str, tuple[Sequence[bool], Sequence[float]]]], out: Path, window: int = 5
) -> Path:
    """Fig. adaptation: per case (row), success (running mean over ``window`` targets) and time to target (s)
    against the target index, for each controller (frozen, adapting, pinv)."""
    fig = new_figure(9.0, 1.8 * len(cases) + 0.6)
    styles = {"frozen": ("tab:blue", "o"), "adapting": ("tab:red", "s"), "pinv": ("tab:gray", "^")}
    for row, (name, runs) in enumerate(cases.items()):
        left: Axes = fig.add_subplot(len(cases), 2, 2 * row + 1)
        right: Axes = fig.add_subplot(len(cases), 2, 2 * row + 2)
        for ctrl, (success, times) in runs.items():
            color, marker = styles.get(ctrl, ("black", "."))
            s = np.asarray(success, float)
            idx = np.arange(1, len(s) + 1)
            running = np.array([s[max(0, k - window + 1) : k + 1].mean() for k in range(len(s))])
            left.plot(idx, running, color=color, label=ctrl, linewidth=1.2)
            right.plot(idx, np.asarray(times, float), marker, color=color, markersize=3, linestyle="none", label=ctrl)
        left.set_ylim(-0.05, 1.05)
        left.set_ylabel(f"{name}\nsuccess")
        right.set_ylabel("time (s)")
        for ax in (left, right):
            ax.grid(True, alpha=0.3)
        if row == 0:
            left.legend(loc="lower right", fontsize="small")
            left.set_title(f"success, running mean of {window} targets", fontsize="small")
            right.set_title("time to target (reached only)", fontsize="small")
    left.set_xlabel("target")
    right.set_xlabel("target")
    fig.tight_layout()
    return save_figure(fig, out)
