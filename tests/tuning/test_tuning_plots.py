"""The tuning figures (dmsnn.tuning.plots) checked by what they draw: the nullclines against their closed forms, the
equilibria against the roots of the quadratic, and the trajectory, the v(t) traces, the f-I curves and Algorithm 1's
steps equal to the data they were drawn from. (That the plots write readable PNGs: test_tuning_analysis.py.)"""

from __future__ import annotations

import numpy as np
import pytest
from drawn import legend_texts

from dmsnn.model.neurons import SPIKE_THRESHOLD_MV, IzhikevichParams
from dmsnn.tuning import plots
from dmsnn.tuning.phase_plane import hopf_current
from dmsnn.tuning.responses import fi_curve, four_pre_response, min_weight_to_fire, phase_trajectory

OUT = IzhikevichParams(0.02, 0.15, -55.0, 6.0)  # the presets' output neuron: b > a, a Hopf point
INTEGRATOR = IzhikevichParams(0.02, -0.1, -55.0, 6.0)  # the paper's integrator: b < a, no Hopf point


@pytest.fixture
def drawn(keep_figures):
    return keep_figures(plots)


def by_label(ax) -> dict:
    return {line.get_label(): line for line in ax.lines if not line.get_label().startswith("_")}


@pytest.mark.parametrize("params, current", [(OUT, 10.0), (INTEGRATOR, 0.0)])
def test_phase_portrait_draws_the_nullclines_the_equilibria_and_the_trajectory(drawn, tmp_path, params, current):
    plots.plot_phase_portrait(params, current, tmp_path / "pp.png", duration_ms=200.0)
    (ax,) = drawn[0].axes
    lines = by_label(ax)
    v_null, u_null = lines[r"$v$-nullcline ($\dot v = 0$)"], lines[r"$u$-nullcline ($\dot u = 0$)"]
    v = v_null.get_xdata()
    np.testing.assert_allclose(v, np.linspace(-90.0, 40.0, 600))
    np.testing.assert_allclose(v_null.get_ydata(), 0.04 * v**2 + 5.0 * v + 140.0 + current)
    np.testing.assert_allclose(u_null.get_ydata(), params.b * v)
    # the equilibria: the real roots of 0.04 v^2 + (5 - b) v + 140 + I = 0, on u = b v
    roots = np.roots([0.04, 5.0 - params.b, 140.0 + current])
    roots = np.sort(roots[np.isreal(roots)].real)
    points = [line for line in ax.lines if line.get_color() == "tab:red" and line.get_linestyle() == "None"]
    drawn_at = np.array(sorted(tuple(line.get_xydata()[0]) for line in points)).reshape(-1, 2)
    np.testing.assert_allclose(drawn_at, np.c_[roots, params.b * roots])
    # the trajectory: every sample in order, each upstroke continued to the peak before a NaN break
    traj = phase_trajectory(params, current, duration_ms=200.0, dt_ms=0.25, substeps=1)
    n_spikes = traj["spike_times_ms"].size
    (path,) = [line for label, line in lines.items() if label.startswith("trajectory from rest")]
    assert f"({n_spikes} spikes; dotted: resets)" in path.get_label()
    xy = path.get_xydata()
    breaks = np.flatnonzero(np.isnan(xy[:, 0]))
    assert breaks.size == n_spikes
    np.testing.assert_array_equal(xy[breaks - 1, 0], SPIKE_THRESHOLD_MV)
    samples = np.delete(xy, np.r_[breaks, breaks - 1], axis=0)
    np.testing.assert_allclose(samples, np.c_[traj["v"], traj["u"]])
    resets = [line for line in ax.lines if line.get_linestyle() == ":"]
    at = np.flatnonzero(traj["reset"])
    assert len(resets) == n_spikes
    for line, k in zip(resets, at):  # from the peak to the reset state
        np.testing.assert_allclose(
            line.get_xydata(), [[SPIKE_THRESHOLD_MV, traj["u"][k - 1]], [traj["v"][k], traj["u"][k]]]
        )
    if params is OUT:
        assert n_spikes > 0 and roots.size == 0  # above I*: no equilibrium, the neuron fires
    else:
        assert n_spikes == 0 and roots.size == 2  # below I*: a stable rest and a saddle
    # the direction field: unit arrows (in axis units) that point where dv/dt and du/dt point
    (field,) = ax.collections
    vg, ug = field.X, field.Y
    assert vg.size == 22 * 16
    dv = 0.04 * vg**2 + 5.0 * vg + 140.0 - ug + current
    du = params.a * (params.b * vg - ug)
    np.testing.assert_allclose(np.hypot(field.U, field.V), 1.0)
    assert np.all(np.sign(field.U) == np.sign(dv)) and np.all(np.sign(field.V) == np.sign(du))
    assert ax.get_xlim() == (-90.0, 40.0)
    assert ax.get_xlabel() == "membrane potential $v$ (mV)" and ax.get_ylabel() == "recovery variable $u$ (mV)"


def test_four_pre_draws_both_traces_their_spikes_and_the_input_pulses(drawn, tmp_path):
    plots.plot_four_pre(INTEGRATOR, None, tmp_path / "four.png")
    top, bottom = drawn[0].axes
    w4, w3 = min_weight_to_fire(INTEGRATOR, 4), min_weight_to_fire(INTEGRATOR, 3)
    weight = 0.5 * (w4 + w3)  # None: the midpoint of the two thresholds
    for ax, k, verdict in ((top, 4, "fires"), (bottom, 3, "no spike")):
        r = four_pre_response(INTEGRATOR, weight, k, 1.0, 0.0, 60.0)
        (trace,) = [line for line in ax.lines if line.get_linestyle() == "-"]
        np.testing.assert_allclose(trace.get_xydata(), np.c_[r["t_ms"], r["v"]])
        assert trace.get_label() == f"{k} inputs: {verdict}"
        ticks, *spikes = ax.collections[::-1]  # the input ticks are drawn last
        np.testing.assert_allclose([seg[0, 0] for seg in ticks.get_segments()], r["input_times_ms"])
        np.testing.assert_allclose(np.diff(r["input_times_ms"]), 1.0)
        assert len(ticks.get_segments()) == k
        assert len(spikes) == r["spike_times_ms"].size
        for seg in (s for coll in spikes for s in coll.get_segments()):
            assert seg[1, 1] == SPIKE_THRESHOLD_MV  # a spike drawn up to the peak
        assert ax.get_ylabel() == "$v$ (mV)"
    assert len([c for c in top.collections]) > 1 and len(bottom.collections) == 1  # 4 fire, 3 do not
    assert f"pulse weight {weight:.3g}" in top.get_title()
    assert bottom.get_xlabel() == "time (ms)" and bottom.get_xlim() == (0.0, 60.0)


def test_fi_curves_draw_each_rate_curve_and_its_bifurcation_currents_in_its_colour(drawn, tmp_path):
    currents = np.linspace(0.0, 30.0, 31)
    plots.plot_fi_curves([("output", OUT), ("integrator", INTEGRATOR)], tmp_path / "fi.png", currents=currents)
    (ax,) = drawn[0].axes
    curves = [line for line in ax.lines if line.get_linestyle() == "-"]
    assert [line.get_label() for line in curves] == [
        "output (a=0.02, b=0.15, c=-55, d=6)",
        "integrator (a=0.02, b=-0.1, c=-55, d=6)",
    ]
    for line, p in zip(curves, (OUT, INTEGRATOR)):
        np.testing.assert_array_equal(line.get_xdata(), currents)
        np.testing.assert_array_equal(line.get_ydata(), fi_curve(p, currents))
        same_colour = [m for m in ax.lines if m is not line and m.get_color() == line.get_color()]
        marks = {m.get_linestyle(): m.get_xdata()[0] for m in same_colour}
        assert marks["--"] == p.bifurcation_current
        assert marks.get(":") == hopf_current(p)  # a dotted Hopf line only where there is a Hopf point
    assert hopf_current(OUT) is not None and hopf_current(INTEGRATOR) is None
    assert ax.get_xlim() == (0.0, 30.0) and ax.get_ylim()[0] == 0.0
    assert ax.get_xlabel() == "constant input current $I$ (model units)"
    assert ax.get_ylabel() == "steady firing rate (Hz)"


def test_fi_curves_by_default_span_the_bifurcation_currents(drawn, tmp_path):
    plots.plot_fi_curves([("output", OUT)], tmp_path / "fi.png")
    (ax,) = drawn[0].axes
    lo, hi = (
        min(OUT.bifurcation_current, hopf_current(OUT)) - 5.0,
        max(OUT.bifurcation_current, hopf_current(OUT)) + 20.0,
    )
    np.testing.assert_allclose(ax.lines[0].get_xdata(), np.linspace(lo, hi, 400))


def test_tuning_trace_draws_xi_and_the_success_against_b(drawn, tmp_path):
    log = [{"b": 0.1, "xi": 0.6, "success_rate": 0.4}, {"b": 0.15, "xi": 0.3, "success_rate": 0.9},
           {"b": 0.2, "xi": 0.45, "success_rate": 1.0}]  # fmt: skip
    plots.plot_tuning_trace(log, tmp_path / "t.png")
    ax, ax2 = drawn[0].axes
    np.testing.assert_array_equal(ax.lines[0].get_xydata(), [[0.1, 0.6], [0.15, 0.3], [0.2, 0.45]])
    np.testing.assert_array_equal(ax2.lines[0].get_xydata(), [[0.1, 40.0], [0.15, 90.0], [0.2, 100.0]])
    assert ax.get_xlabel() == "output neuron parameter b" and ax.get_ylabel() == r"$\xi$ (dimensionless)"
    assert ax2.get_ylabel() == "successful trials (%)" and ax2.get_ylim() == (-2.0, 102.0)
    assert legend_texts(ax) == [r"$\xi$ (held-out targets)", "success"]
