"""Tests of dmsnn.tuning (phase-plane analysis, simulated rheobase, coincidence detection, plots).

Ground truth is computed independently here: equilibria from numpy.roots / scipy brentq on
f(v, b v) = 0, Jacobians by central differences of (f, g), eigenvalues by numpy.linalg.eigvals,
a plain-Python version of the engine scheme for traces.
"""

from __future__ import annotations

import json
import math
from dataclasses import FrozenInstanceError

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from dmsnn.model.neurons import IzhikevichParams
from dmsnn.tuning import (
    classify,
    describe,
    equilibria,
    fi_curve,
    firing_rate,
    four_pre_response,
    hopf_current,
    linearization,
    min_weight_to_fire,
    phase_trajectory,
    rheobase,
    simulate_neuron,
    u_nullcline,
    v_nullcline,
)
from dmsnn.tuning.plots import plot_fi_curves, plot_four_pre, plot_phase_portrait

FAST = IzhikevichParams(0.1, 0.2, -65.0, 2.0)  # input (sensory) neuron, b > a
OUT = IzhikevichParams(0.02, 0.15, -55.0, 6.0)  # output (motor) neuron of the presets, b > a
INTEGRATOR = IzhikevichParams(0.02, -0.1, -55.0, 6.0)  # the paper's integrator, b < a
SADDLE_NODE = IzhikevichParams(0.1, 0.05, -65.0, 2.0)  # b < a: no Hopf point
ALL = [FAST, OUT, INTEGRATOR, SADDLE_NODE]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def f(v, u, current):
    return 0.04 * v**2 + 5 * v + 140 - u + current


def g(p, v, u):
    return p.a * (p.b * v - u)


def numerical_jacobian(p, v, u, current, h=1e-5):
    return np.array(
        [
            [
                (f(v + h, u, current) - f(v - h, u, current)) / (2 * h),
                (f(v, u + h, current) - f(v, u - h, current)) / (2 * h),
            ],
            [(g(p, v + h, u) - g(p, v - h, u)) / (2 * h), (g(p, v, u + h) - g(p, v, u - h)) / (2 * h)],
        ]
    )


def closed_form_i_star(b):
    return (5 - b) ** 2 / 0.16 - 140


# ---------------------------------------------------------------- nullclines and equilibria


def test_nullclines():
    v = np.linspace(-90, 40, 7)
    np.testing.assert_allclose(v_nullcline(v, 3.0), 0.04 * v**2 + 5 * v + 143)
    assert np.all(np.abs(f(v, v_nullcline(v, 3.0), 3.0)) < 1e-9)  # dv/dt = 0 on it
    np.testing.assert_allclose(u_nullcline(OUT, v), 0.15 * v)
    assert np.all(np.abs(g(OUT, v, u_nullcline(OUT, v))) < 1e-12)


def test_i_star_values():
    assert FAST.bifurcation_current == pytest.approx(4.0, abs=1e-12)
    for p in ALL:
        assert p.bifurcation_current == pytest.approx(closed_form_i_star(p.b))


@pytest.mark.parametrize("p", ALL)
def test_single_double_equilibrium_at_i_star(p):
    eqs = equilibria(p, p.bifurcation_current)
    assert len(eqs) == 1
    e = eqs[0]
    assert e.kind == "saddle-node"
    roots = np.roots([0.04, 5 - p.b, 140 + closed_form_i_star(p.b)])
    assert e.v == pytest.approx(float(np.mean(roots.real)), abs=1e-6)
    assert e.u == pytest.approx(p.b * e.v)
    assert abs(e.det) < 1e-9
    assert np.min(np.abs(np.linalg.eigvals(numerical_jacobian(p, e.v, e.u, p.bifurcation_current)))) < 1e-6
    # just off I*: two equilibria below, none above
    assert len(equilibria(p, p.bifurcation_current - 1e-4)) == 2
    assert equilibria(p, p.bifurcation_current + 1e-4) == []


@pytest.mark.parametrize("p", ALL)
@pytest.mark.parametrize("offset", [0.5, 3.0, 20.0])
def test_two_equilibria_below_i_star(p, offset):
    current = p.bifurcation_current - offset
    eqs = equilibria(p, current)
    assert len(eqs) == 2
    ref = np.sort(np.roots([0.04, 5 - p.b, 140 + current]).real)
    v_sn = -(5 - p.b) / 0.08
    lo = brentq(lambda v: f(v, p.b * v, current), -300.0, v_sn)
    hi = brentq(lambda v: f(v, p.b * v, current), v_sn, 200.0)
    for e, r, b in zip(eqs, ref, (lo, hi)):
        assert e.v == pytest.approx(r, abs=1e-8)
        assert e.v == pytest.approx(b, abs=1e-8)
        assert f(e.v, e.u, current) == pytest.approx(0.0, abs=1e-8)
        assert g(p, e.v, e.u) == pytest.approx(0.0, abs=1e-12)
        jac = numerical_jacobian(p, e.v, e.u, current)
        np.testing.assert_allclose(linearization(p, e.v), jac, atol=1e-6)
        ref_ev = np.linalg.eigvals(jac)
        ref_ev = ref_ev[np.lexsort((ref_ev.imag, ref_ev.real))]
        assert np.iscomplexobj(e.eigenvalues) and e.eigenvalues.shape == (2,)
        np.testing.assert_allclose(e.eigenvalues, ref_ev, atol=1e-6)
        assert e.trace == pytest.approx(np.trace(jac), abs=1e-6)
        assert e.det == pytest.approx(np.linalg.det(jac), abs=1e-6)
    lower, upper = eqs
    assert upper.det < 0 and upper.kind == "saddle"
    if offset >= 3.0:  # well below I* (and below any Hopf current): the rest state is an attractor
        assert lower.kind.startswith("stable") and np.all(ref_ev.real != 0)
        assert np.all(lower.eigenvalues.real < 0)


def test_no_equilibrium_above_i_star():
    for p in ALL:
        assert equilibria(p, p.bifurcation_current + 1.0) == []


def test_equilibrium_is_frozen():
    e = equilibria(FAST, 0.0)[0]
    with pytest.raises(FrozenInstanceError):
        e.v = 0.0  # type: ignore[misc]
    assert e.v == pytest.approx(-70.0) and e.u == pytest.approx(-14.0)  # 0.04 v^2 + 4.8 v + 140 = 0


@settings(max_examples=60, deadline=None)
@given(b=st.floats(-0.5, 0.5), a=st.floats(0.005, 0.2), below=st.floats(0.01, 60.0))
def test_equilibria_property(a, b, below):
    p = IzhikevichParams(a, b, -60.0, 4.0)
    current = closed_form_i_star(b) - below
    eqs = equilibria(p, current)
    ref = np.sort(np.roots([0.04, 5 - b, 140 + current]).real)
    assert [e.v for e in eqs] == pytest.approx(list(ref), abs=1e-6)
    assert eqs[1].kind == "saddle"
    assert eqs[0].kind != "saddle"


# ---------------------------------------------------------------- classification


@pytest.mark.parametrize(
    "L,kind",
    [
        ([[-1.0, 0.0], [0.0, -2.0]], "stable node"),
        ([[-1.0, -5.0], [5.0, -1.0]], "stable focus"),
        ([[1.0, 0.0], [0.0, 2.0]], "unstable node"),
        ([[1.0, -5.0], [5.0, 1.0]], "unstable focus"),
        ([[1.0, 0.0], [0.0, -1.0]], "saddle"),
        ([[2.0, 3.0], [1.0, -4.0]], "saddle"),
        ([[0.0, -1.0], [1.0, 0.0]], "center"),
        ([[1.0, 1.0], [1.0, 1.0]], "saddle-node"),
        ([[-3.0, 0.0], [0.0, 0.0]], "saddle-node"),
        ([[-2.0, 1.0], [-1.0, 0.0]], "stable node"),  # repeated eigenvalue -1
    ],
)
def test_classify_by_construction(L, kind):
    assert classify(np.array(L)) == kind


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=4, max_size=4))
def test_classify_agrees_with_eigenvalues(entries):
    L = np.array(entries).reshape(2, 2)
    kind = classify(L)
    ev = np.linalg.eigvals(L)
    det = np.prod(ev).real
    disc = np.trace(L) ** 2 - 4 * np.linalg.det(L)  # the node/focus boundary: a repeated eigenvalue
    if abs(det) < 1e-6 or abs(ev.real.sum()) < 1e-6 or abs(disc) < 1e-9 * max(1.0, np.trace(L) ** 2):
        return  # borderline cases are covered by construction above
    if det < 0:
        assert kind == "saddle"
        assert ev.real.min() < 0 < ev.real.max()
    else:
        assert kind.split()[0] == ("stable" if np.all(ev.real < 0) else "unstable")
        assert kind.split()[1] == ("focus" if np.any(np.abs(ev.imag) > 1e-9) else "node")


def test_classify_model_equilibria_across_hopf():
    """For b > a the rest state is a stable focus just below I_H and an unstable focus just above."""
    for p in (FAST, OUT):
        i_h = hopf_current(p)
        below = equilibria(p, i_h - 0.01)[0]
        above = equilibria(p, i_h + 0.01)[0]
        assert below.kind == "stable focus" and above.kind == "unstable focus"
        at = equilibria(p, i_h)[0]
        assert classify(linearization(p, at.v), tol=1e-6) == "center"


# ---------------------------------------------------------------- Hopf current


def test_hopf_current_values():
    assert hopf_current(OUT) == pytest.approx(6.91, abs=1e-3)
    assert hopf_current(FAST) == pytest.approx(3.9375, abs=1e-12)
    assert hopf_current(INTEGRATOR) is None
    assert hopf_current(SADDLE_NODE) is None
    assert hopf_current(IzhikevichParams(0.1, 0.1, -65, 2)) is None  # b == a: Bogdanov-Takens, no Hopf


@pytest.mark.parametrize("p", [FAST, OUT, IzhikevichParams(0.05, 0.25, -65, 2)])
def test_hopf_current_is_where_rest_trace_vanishes(p):
    """Independent: brentq the lower equilibrium at I_H, numerical Jacobian has trace 0, det > 0."""
    i_h = hopf_current(p)
    assert i_h < p.bifurcation_current  # the Hopf point precedes the saddle-node
    v_sn = -(5 - p.b) / 0.08
    v = brentq(lambda x: f(x, p.b * x, i_h), -300.0, v_sn)
    jac = numerical_jacobian(p, v, p.b * v, i_h)
    assert np.trace(jac) == pytest.approx(0.0, abs=1e-6)
    assert np.linalg.det(jac) > 0


# ---------------------------------------------------------------- simulation


def reference_trace(p, current, n_steps, dt=1.0, substeps=4):
    """Plain-Python NeMo scheme (kernel docstring), with the initial state first."""
    v, u = p.resting_state
    h = dt / substeps
    vs, us, spikes = [v], [u], []
    for t in range(n_steps):
        for _ in range(substeps):
            if v < 30.0:
                v = v + h * ((0.04 * v + 5.0) * v + 140.0 - u + current)  # the kernel's evaluation order
        u = u + dt * p.a * (p.b * v - u)
        if v >= 30.0:
            v, u = p.c, u + p.d
            spikes.append(t * dt)
        vs.append(v)
        us.append(u)
    return np.array(spikes), np.array(vs), np.array(us)


@pytest.mark.parametrize("p,current", [(FAST, 10.0), (OUT, 8.0), (INTEGRATOR, 30.0)])
def test_simulate_neuron_matches_reference(p, current):
    spikes, v, u = simulate_neuron(p, current, duration_ms=300.0)
    ref_s, ref_v, ref_u = reference_trace(p, current, 300)
    assert v.shape == u.shape == (301,)
    assert spikes.size >= 2
    np.testing.assert_array_equal(spikes, ref_s)
    np.testing.assert_allclose(v, ref_v, atol=1e-9)
    np.testing.assert_allclose(u, ref_u, atol=1e-9)
    traj = phase_trajectory(p, current, duration_ms=300.0)
    np.testing.assert_allclose(traj["v"], v)
    assert np.all(traj["v"][traj["reset"]] == p.c)
    assert traj["reset"].sum() == spikes.size


def test_rheobase_fast_spiking_between_hopf_and_saddle_node():
    """b > a: rest loses stability at I_H = 3.9375 < I* = 4; the subcritical Hopf lets the step
    from the I = 0 rest state reach the coexisting spiking cycle slightly below I_H."""
    r = rheobase(FAST)
    assert hopf_current(FAST) * (1 - 0.03) <= r <= FAST.bifurcation_current
    assert abs(r - 4.0) / 4.0 < 0.05


def test_rheobase_output_neuron_between_hopf_and_saddle_node():
    r = rheobase(OUT)
    assert hopf_current(OUT) * (1 - 0.02) <= r <= OUT.bifurcation_current


@pytest.mark.parametrize("p", [SADDLE_NODE, INTEGRATOR])
def test_rheobase_saddle_node_case_matches_i_star(p):
    """b < a: no Hopf point, spiking starts where the equilibria vanish (I*)."""
    assert p.b < p.a
    r = rheobase(p)
    assert abs(r - p.bifurcation_current) / p.bifurcation_current < 0.03
    assert firing_rate(p, r) > 0 and firing_rate(p, p.bifurcation_current - 0.3) == 0


def test_rheobase_custom_bracket_is_expanded():
    r = rheobase(FAST, lo=10.0, hi=11.0)  # both ends spike: lo is moved down
    assert r == pytest.approx(rheobase(FAST), abs=2e-3)
    r = rheobase(FAST, lo=-5.0, hi=-4.0)  # neither spikes: hi is moved up
    assert r == pytest.approx(rheobase(FAST), abs=2e-3)


@pytest.mark.parametrize("p", [FAST, OUT, INTEGRATOR])
def test_fi_curve_zero_below_and_increasing_above(p):
    r = rheobase(p)
    below = fi_curve(p, r - np.array([0.02, 0.5, 2.0, 10.0]) * max(1.0, abs(r)))
    assert np.all(below == 0)
    currents = np.linspace(r, r + 15.0, 61)
    rates = fi_curve(p, currents)
    assert np.all(rates > 0)
    # non-decreasing up to the 1 ms quantisation of the discrete scheme (a spike-count jitter
    # of one per 1.5 s window, or a few % where the period is only a few steps)
    drops = rates[:-1] - rates[1:]
    assert np.all(drops <= np.maximum(1.5, 0.05 * rates[:-1]))
    assert rates[-1] > rates[0] + 10.0
    # consistent with the single-current helper
    assert firing_rate(p, currents[20]) == pytest.approx(rates[20])


# ---------------------------------------------------------------- coincidence detection


@pytest.mark.parametrize("p", [INTEGRATOR, OUT])
def test_four_pre_threshold(p):
    w = min_weight_to_fire(p, 4, 1.0)
    fired = four_pre_response(p, w, n_pre=4)
    assert fired["fired"] and fired["spike_times_ms"].size >= 1
    np.testing.assert_allclose(fired["input_times_ms"], [10.0, 11.0, 12.0, 13.0])
    assert fired["spike_times_ms"][0] >= 10.0
    assert not four_pre_response(p, w, n_pre=3)["fired"]
    assert not four_pre_response(p, w - 0.01, n_pre=4)["fired"]
    w3 = min_weight_to_fire(p, 3, 1.0)
    assert w3 > w
    # coincidence detection: the same four inputs spread out need a larger weight
    assert min_weight_to_fire(p, 4, 10.0) > w


def test_four_pre_without_input_stays_at_rest():
    r = four_pre_response(INTEGRATOR, 0.0, n_pre=4)
    assert not r["fired"]
    np.testing.assert_allclose(r["v"], INTEGRATOR.resting_state[0], atol=1e-9)
    assert r["t_ms"].shape == r["v"].shape == (101,)


# ---------------------------------------------------------------- describe


@pytest.mark.parametrize("p,current", [(OUT, 5.0), (INTEGRATOR, 0.0), (FAST, 10.0)])
def test_describe(p, current):
    d = describe(p, current)
    keys = {
        "I_star",
        "hopf_current",
        "equilibria",
        "eigenvalues",
        "classification",
        "rheobase_simulated",
        "firing_rate_hz",
        "note",
    }
    assert keys <= set(d)
    json.loads(json.dumps(d))  # JSON-serialisable
    assert d["I_star"] == pytest.approx(closed_form_i_star(p.b))
    n_eq = len(np.roots([0.04, 5 - p.b, 140 + current])) if current < p.bifurcation_current else 0
    assert len(d["equilibria"]) == len(d["eigenvalues"]) == len(d["classification"]) == n_eq
    for pairs in d["eigenvalues"]:
        assert len(pairs) == 2 and all(len(z) == 2 for z in pairs)
    assert isinstance(d["note"], str) and "I*" in d["note"]
    if p.b > p.a:
        assert "Hopf" in d["note"]
    assert (d["firing_rate_hz"] > 0) == (current > d["rheobase_simulated"])
    assert math.isfinite(d["rheobase_simulated"])


# ---------------------------------------------------------------- plots


def _is_png(path):
    data = path.read_bytes()
    return len(data) > 1000 and data[:8] == PNG_MAGIC


def test_plots_write_pngs(tmp_path):
    p1 = plot_phase_portrait(OUT, 10.0, tmp_path / "pp.png")
    p2 = plot_phase_portrait(INTEGRATOR, 0.0, tmp_path / "sub" / "pp0.png")
    p3 = plot_four_pre(INTEGRATOR, None, tmp_path / "four.png")
    p4 = plot_fi_curves(
        [("input", FAST), ("output", OUT), ("integrator", INTEGRATOR)],
        tmp_path / "fi.png",
        currents=np.linspace(0, 30, 61),
    )
    for path in (p1, p2, p3, p4):
        assert path.exists() and _is_png(path)
    assert not list(tmp_path.glob(".*.tmp.png"))  # atomic writer left no temp files
