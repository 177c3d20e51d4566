"""Tuning figures: phase portrait (Fig. phase_portrait), coincidence detection (Fig. four_pre), f-I curves, and the
STDP windows of the rule S tunes (Fig. stdp).

Same style as every figure of the package (:mod:`dmsnn.plotting`): a stand-alone Agg :class:`Figure` (no pyplot),
written atomically as PNG by :func:`dmsnn.plotting.save_figure`; every function
returns the written :class:`pathlib.Path`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from dmsnn.model.neurons import SPIKE_THRESHOLD_MV, IzhikevichParams
from dmsnn.model.stdp import StdpRule
from dmsnn.plotting import new_figure, save_figure

from .phase_plane import equilibria, hopf_current, u_nullcline, v_nullcline
from .responses import fi_curve, four_pre_response, min_weight_to_fire, phase_trajectory

__all__ = [
    "plot_phase_portrait",
    "plot_four_pre",
    "plot_fi_curves",
    "plot_tuning_trace",
    "plot_stdp",
    "plot_stdp_windows",
]

_MARKERS = {  # kind -> (marker, filled)
    "stable node": ("o", True),
    "stable focus": ("o", True),
    "unstable node": ("o", False),
    "unstable focus": ("o", False),
    "center": ("s", False),
    "saddle": ("x", True),
    "saddle-node": ("D", False),
}


def _params_text(p: IzhikevichParams) -> str:
    return f"a={p.a:g}, b={p.b:g}, c={p.c:g}, d={p.d:g}"


def plot_phase_portrait(
    params: IzhikevichParams,
    current: float,
    out: Path | str,
    v_range: tuple[float, float] = (-90.0, 40.0),
    duration_ms: float = 300.0,
    dt_ms: float = 0.25,
    substeps: int = 1,
) -> Path:
    """Phase plane (v, u): nullclines, equilibria by kind, sparse direction field, one trajectory.

    Equilibria: filled circle = stable, open circle = unstable node/focus, x = saddle,
    open diamond = saddle-node. The trajectory starts at the I = 0 rest state and is
    simulated with the engine kernel for ``duration_ms`` ms at constant ``current`` (by default
    with a finer step than the network's, dt = 0.25 ms without sub-steps, so the curve is
    smooth; pass dt_ms=1, substeps=4 for the network's scheme); spike resets
    (v <- c, u <- u + d) are drawn as dotted jumps.
    """
    v_lo, v_hi = float(v_range[0]), float(v_range[1])
    eqs = equilibria(params, current)
    traj = phase_trajectory(params, current, duration_ms=duration_ms, dt_ms=dt_ms, substeps=substeps)
    v_t, u_t = traj["v"], traj["u"]

    # u range: around the trajectory, the equilibria and the v-nullcline's minimum (at v = -62.5)
    vn_min = float(v_nullcline(-62.5, current))
    u_pts = np.concatenate([u_t, [e.u for e in eqs], [vn_min], [params.b * params.c]])
    u_lo, u_hi = float(np.min(u_pts)), float(np.max(u_pts))
    pad = max(0.25 * (u_hi - u_lo), 3.0)
    u_lo, u_hi = u_lo - pad, u_hi + pad

    fig = new_figure(6.4, 4.8)
    ax: Axes = fig.add_subplot(1, 1, 1)

    # direction field, arrows normalised in axis units so that both variables are visible
    vg, ug = np.meshgrid(np.linspace(v_lo, v_hi, 22), np.linspace(u_lo, u_hi, 16))
    dv = 0.04 * vg * vg + 5.0 * vg + 140.0 - ug + current
    du = params.a * (params.b * vg - ug)
    sx, sy = dv / (v_hi - v_lo), du / (u_hi - u_lo)
    norm = np.hypot(sx, sy)
    norm[norm == 0] = 1.0
    ax.quiver(vg, ug, sx / norm, sy / norm, angles="xy", color="0.7", width=0.0025, headwidth=4, scale=30.0, zorder=1)

    vv = np.linspace(v_lo, v_hi, 600)
    ax.plot(vv, v_nullcline(vv, current), color="black", linewidth=1.6, label=r"$v$-nullcline ($\dot v = 0$)")
    ax.plot(
        vv, u_nullcline(params, vv), color="black", linewidth=1.6, linestyle="--", label=r"$u$-nullcline ($\dot u = 0$)"
    )

    # trajectory, broken at resets: each upstroke is continued to the 30 mV peak (solid) and the
    # reset jump (v <- c, u <- u + d) drawn dotted
    idx = np.flatnonzero(traj["reset"])
    seg_v, seg_u = v_t.astype(float), u_t.astype(float)
    if idx.size:
        pv, pu = [], []
        start = 0
        for k in idx:
            pv.extend([*v_t[start:k], SPIKE_THRESHOLD_MV, np.nan])
            pu.extend([*u_t[start:k], u_t[k - 1], np.nan])
            ax.plot(
                [SPIKE_THRESHOLD_MV, v_t[k]],
                [u_t[k - 1], u_t[k]],
                color="tab:blue",
                linestyle=":",
                linewidth=0.9,
                zorder=2,
            )
            start = k
        pv.extend(v_t[start:])
        pu.extend(u_t[start:])
        seg_v, seg_u = np.asarray(pv, float), np.asarray(pu, float)
    ax.plot(
        seg_v,
        seg_u,
        color="tab:blue",
        linewidth=1.2,
        zorder=2,
        label=f"trajectory from rest, {duration_ms:g} ms, Euler {dt_ms:g} ms "
        f"({traj['spike_times_ms'].size} spikes; dotted: resets)",
    )
    ax.plot([v_t[0]], [u_t[0]], marker="s", color="tab:blue", markersize=5, linestyle="none", zorder=3)

    seen: set[str] = set()
    for e in eqs:
        marker, filled = _MARKERS.get(e.kind, ("o", False))
        kw = dict(
            marker=marker,
            markersize=9,
            linestyle="none",
            zorder=4,
            color="tab:red",
            markeredgewidth=2.0 if marker == "x" else 1.5,
        )
        if marker != "x":
            kw["markerfacecolor"] = "tab:red" if filled else "white"
            kw["markeredgecolor"] = "tab:red"
        label = f"{e.kind} ({e.v:.1f} mV, {e.u:.1f})" if e.kind not in seen else None
        seen.add(e.kind)
        ax.plot([e.v], [e.u], label=label, **kw)

    ax.axvline(SPIKE_THRESHOLD_MV, color="0.5", linewidth=0.8, linestyle="-.")
    ax.set_xlim(v_lo, v_hi)
    ax.set_ylim(u_lo, u_hi)
    ax.set_xlabel("membrane potential $v$ (mV)")
    ax.set_ylabel("recovery variable $u$ (mV)")
    i_h = hopf_current(params)
    hopf = f", $I_H$ = {i_h:.3g}" if i_h is not None else ""
    ax.set_title(
        f"phase portrait, {_params_text(params)}\n$I$ = {current:g}, $I^*$ = {params.bifurcation_current:.4g}{hopf}",
        fontsize="medium",
    )
    ax.legend(loc="lower right", fontsize="x-small", framealpha=0.9)
    fig.tight_layout()
    return save_figure(fig, out)


def plot_four_pre(
    params: IzhikevichParams,
    weight: float | None,
    out: Path | str,
    n_pre: int = 4,
    spacing_ms: float = 1.0,
    bias: float = 0.0,
    duration_ms: float = 60.0,
) -> Path:
    """v(t) of one neuron receiving ``n_pre`` closely timed pulses (fires) and ``n_pre - 1`` (should not).

    ``weight`` (model current units per pulse) should lie between the thresholds
    :func:`min_weight_to_fire` for ``n_pre`` and ``n_pre - 1`` inputs; ``None`` picks their
    midpoint. Input arrival times are marked as ticks; spikes as vertical lines to 30 mV.
    """
    if n_pre < 2:
        raise ValueError("n_pre must be >= 2 (the comparison trace has n_pre - 1 inputs)")
    w_n = min_weight_to_fire(params, n_pre, spacing_ms, bias)
    w_m = min_weight_to_fire(params, n_pre - 1, spacing_ms, bias)
    if weight is None:
        weight = 0.5 * (w_n + w_m)
    fig = new_figure(6.4, 4.6)
    axes = [fig.add_subplot(2, 1, 1)]
    axes.append(fig.add_subplot(2, 1, 2, sharex=axes[0]))
    for ax, k, color in zip(axes, (n_pre, n_pre - 1), ("tab:red", "tab:blue")):
        r = four_pre_response(params, weight, k, spacing_ms, bias, duration_ms)
        t, v = r["t_ms"], r["v"]
        ax.plot(t, v, color=color, linewidth=1.2, label=f"{k} inputs: {'fires' if r['fired'] else 'no spike'}")
        dt = float(t[1] - t[0])
        for ts in r["spike_times_ms"]:  # the reset shows at the end of the spiking step
            k = int(round(ts / dt)) + 1
            ax.vlines(t[k], v[k], SPIKE_THRESHOLD_MV, color=color, linewidth=1.2)
        v_lo = float(np.min(v))
        ax.vlines(r["input_times_ms"], v_lo - 12.0, v_lo - 4.0, color="black", linewidth=1.5, label="input pulses")
        ax.axhline(SPIKE_THRESHOLD_MV, color="0.6", linewidth=0.8, linestyle=":")
        ax.set_ylabel("$v$ (mV)")
        ax.set_ylim(v_lo - 15.0, SPIKE_THRESHOLD_MV + 8.0)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    axes[1].set_xlabel("time (ms)")
    axes[1].set_xlim(0.0, duration_ms)
    axes[0].set_title(
        f"coincidence detection, {_params_text(params)}, bias {bias:g}\n"
        f"pulse weight {weight:.3g} (thresholds: {n_pre} inputs {w_n:.3g}, {n_pre - 1} inputs {w_m:.3g}),"
        f" {spacing_ms:g} ms apart",
        fontsize="small",
    )
    fig.tight_layout()
    return save_figure(fig, out)


def plot_fi_curves(
    curves: Sequence[tuple[str, IzhikevichParams]],
    out: Path | str,
    currents: np.ndarray | Sequence[float] | None = None,
) -> Path:
    """Steady firing rate (Hz) vs constant current for each (label, params) set.

    Each set's I* is drawn as a dashed vertical line and its Hopf current (if any) as a dotted
    one, in the curve's colour. Default currents: 400 points from the lowest bifurcation
    current - 5 to the highest + 20.
    """
    if currents is None:
        marks = [m for _, p in curves for m in (p.bifurcation_current, hopf_current(p)) if m is not None]
        lo, hi = (min(marks) - 5.0, max(marks) + 20.0) if marks else (0.0, 30.0)
        currents = np.linspace(lo, hi, 400)
    cur = np.asarray(currents, dtype=float)
    fig = new_figure(6.4, 4.2)
    ax: Axes = fig.add_subplot(1, 1, 1)
    colors = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")
    for k, (label, p) in enumerate(curves):
        color = colors[k % len(colors)]
        ax.plot(cur, fi_curve(p, cur), color=color, linewidth=1.4, label=f"{label} ({_params_text(p)})")
        ax.axvline(
            p.bifurcation_current,
            color=color,
            linestyle="--",
            linewidth=0.9,
            label=f"$I^*$ = {p.bifurcation_current:.4g}",
        )
        i_h = hopf_current(p)
        if i_h is not None:
            ax.axvline(i_h, color=color, linestyle=":", linewidth=0.9, label=f"$I_H$ = {i_h:.4g}")
    ax.set_xlim(float(cur.min()), float(cur.max()))
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("constant input current $I$ (model units)")
    ax.set_ylabel("steady firing rate (Hz)")
    ax.set_title("f-I curves (engine: dt 1 ms, 4 sub-steps; rate after 500 ms transient)", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="x-small")
    fig.tight_layout()
    return save_figure(fig, out)


def plot_tuning_trace(log: Sequence[dict], out: Path | str) -> Path:
    """Algorithm 1 steps: ξ (left) and servo success (right) against the output neurons' b."""
    fig = new_figure(6.4, 4.0)
    ax: Axes = fig.add_subplot(1, 1, 1)
    b = [e["b"] for e in log]
    ax.plot(b, [e["xi"] for e in log], "o-", color="black", label=r"$\xi$ (held-out targets)")
    ax.set_xlabel("output neuron parameter b")
    ax.set_ylabel(r"$\xi$ (dimensionless)")
    ax.grid(True, alpha=0.3)
    ax2: Axes = ax.twinx()
    ax2.plot(b, [100 * e["success_rate"] for e in log], "s--", color="tab:red", label="success")
    ax2.set_ylabel("successful trials (%)", color="tab:red")
    ax2.set_ylim(-2, 102)
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="best", fontsize="small")
    ax.set_title("Algorithm 1: tuning b of the output neurons")
    fig.tight_layout()
    return save_figure(fig, out)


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
