"""STDP windows (eqs. sym_STDP, asym_STDP) and the raster-based kernel ``stdp_update``."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from dmsnn.engine.base import PlasticityRule
from dmsnn.engine.kernels import Plasticity, Topology, stdp_update
from dmsnn.engine.stdp_numpy import stdp_step
from dmsnn.model import StdpRule


def sym(dt: float, s: float, tau1: float, tau2: float, sign: float = -1.0) -> float:
    """Symmetric window written out: S (1 - (dt/tau1)^2) exp(sign |dt| / tau2)."""
    return s * (1.0 - (dt / tau1) ** 2) * math.exp(sign * abs(dt) / tau2)


DTS = np.concatenate([np.linspace(-30, 30, 121), [-0.3, 0.3, 19.99, 20.01, 29.999]])


# ---------------------------------------------------------------- symmetric rule


def test_symmetric_default_matches_formula():
    rule = StdpRule()
    for dt in DTS:
        assert rule(dt) == pytest.approx(sym(dt, 0.005, 20.0, 18.0), rel=1e-12, abs=1e-18)


def test_symmetric_custom_parameters():
    rule = StdpRule(s=0.05, tau1_ms=15.0, tau2_ms=9.0, window_ms=40.0)
    for dt in np.linspace(-40, 40, 81):
        assert rule(dt) == pytest.approx(sym(dt, 0.05, 15.0, 9.0), rel=1e-12, abs=1e-18)


def test_symmetric_is_even_and_vectorised():
    rule = StdpRule()
    dts = np.linspace(0, 35, 71)
    np.testing.assert_array_equal(rule(dts), rule(-dts))
    np.testing.assert_allclose(rule(dts), [float(rule(d)) for d in dts], rtol=0, atol=0)


def test_symmetric_sign_and_zero_crossing():
    rule = StdpRule()
    assert rule(20.0) == pytest.approx(0.0, abs=1e-15)
    assert rule(-20.0) == pytest.approx(0.0, abs=1e-15)
    inside = np.linspace(-19.9, 19.9, 200)
    assert np.all(rule(inside) > 0)
    outside = np.concatenate([np.linspace(-30, -20.1, 50), np.linspace(20.1, 30, 50)])
    assert np.all(rule(outside) < 0)
    assert rule(0.0) == pytest.approx(0.005)


def test_zero_outside_window():
    for rule in (StdpRule(), StdpRule(decay_sign="printed"), StdpRule(kind="antisymmetric")):
        assert rule(30.0) != 0.0 and rule(-30.0) != 0.0
        for dt in (30.001, 31.0, 100.0, -30.5, -1e4):
            assert rule(dt) == 0.0


def test_printed_decay_sign_formula():
    rule = StdpRule(decay_sign="printed")
    for dt in DTS:
        assert rule(dt) == pytest.approx(sym(dt, 0.005, 20.0, 18.0, sign=+1.0), rel=1e-12, abs=1e-18)
    assert rule(25.0) < StdpRule()(25.0)  # printed exp(+|dt|/tau2) deepens the depression lobe


def test_window_integrals():
    """Over the 30 ms window: default (decaying) rule nets potentiation, printed rule nets depression.

    Closed-form check values (scipy quad of the formula above): +0.0778 and -0.0504 ms (S = 0.005).
    """
    for rule, sign, expected_sign in ((StdpRule(), -1.0, +1), (StdpRule(decay_sign="printed"), +1.0, -1)):
        ref, _ = quad(lambda t, sign=sign: sym(t, 0.005, 20.0, 18.0, sign), -30, 30, points=[0.0])
        got, _ = quad(lambda t, rule=rule: float(rule(t)), -30, 30, points=[0.0, -20.0, 20.0], limit=200)
        assert got == pytest.approx(ref, rel=1e-8)
        assert np.sign(got) == expected_sign
        # the sampled table (1 ms) agrees in sign (trapezoid sum)
        tab = rule.table(1.0)
        assert np.sign(np.trapezoid(tab) if hasattr(np, "trapezoid") else np.trapz(tab)) == expected_sign


# ---------------------------------------------------------------- antisymmetric rule


def test_antisymmetric_formula_and_sign():
    rule = StdpRule(kind="antisymmetric", s_a=0.004, s_b=0.007, tau_a_ms=15.0, tau_b_ms=25.0)
    for dt in DTS:
        if dt <= 0:
            expected = -0.004 * math.exp(dt / 15.0)  # decaying as |dt| grows
            assert rule(dt) < 0
        else:
            expected = 0.007 * math.exp(-dt / 25.0)
            assert rule(dt) > 0
        assert rule(dt) == pytest.approx(expected, rel=1e-12)
    assert rule(0.0) == pytest.approx(-0.004)  # dt = 0 belongs to the depression branch
    assert rule(1e-9) == pytest.approx(0.007, rel=1e-6)
    assert rule(-1e-9) == pytest.approx(-0.004, rel=1e-6)
    # magnitudes decay away from 0 on both sides
    assert np.all(np.diff(np.abs(rule(np.linspace(0.5, 30, 50)))) < 0)
    assert np.all(np.diff(np.abs(rule(np.linspace(-30, 0, 50)))) > 0)


# ---------------------------------------------------------------- table


def test_table_sampling(apply):
    rule = StdpRule()
    tab = rule.table(1.0)
    assert tab.shape == (61,)
    assert tab[30] == pytest.approx(rule.s)
    for k in range(61):
        assert tab[k] == pytest.approx(sym(k - 30, 0.005, 20.0, 18.0), rel=1e-12, abs=1e-18)
    tab2 = rule.table(0.5)
    assert tab2.shape == (121,)
    assert tab2[60 + 7] == pytest.approx(sym(3.5, 0.005, 20.0, 18.0))
    anti = StdpRule(kind="antisymmetric").table(1.0)
    assert anti.shape == (61,)
    assert anti[30] == pytest.approx(-0.005) and anti[31] == pytest.approx(0.005 * math.exp(-1 / 20))


# ---------------------------------------------------------------- the kernel and the NumPy rule on hand rasters


@pytest.fixture(params=["numba", "numba-threads", "numpy"])
def apply(request):
    """The Numba kernel (in one part, then in three parts on the pool's threads), then the reference backend's
    NumPy implementation, on the same hand raster."""
    return functools.partial(run_rule, request.param)


def run_rule(
    impl,
    rule,
    times,
    neurons,
    n_in,
    n_out,
    exc=None,
    inh=None,
    c_e=4.0,
    c_i=-4.0,
    inh_sign=1.0,
    budget=0.0,
    nearest=None,
    row_budget=0.0,
):
    exc = np.zeros((n_in, n_out)) if exc is None else np.array(exc, dtype=float)
    inh = np.zeros((n_in, n_out)) if inh is None else np.array(inh, dtype=float)
    nearest = (rule.pairing == "nearest") if nearest is None else nearest
    t = np.array(times, dtype=np.int64)
    i = np.array(neurons, dtype=np.int64)
    net = exc + inh
    colsum = (exc - inh).sum(axis=0)
    empty = np.empty(0, np.int64)
    constants = PlasticityRule(rule.table(1.0), nearest, c_e, c_i, inh_sign, budget, row_budget)
    if impl == "numpy":  # the reference backend's independent implementation
        changed = stdp_step(constants, n_in, exc, inh, t, i)
        return exc, inh, changed
    topo = Topology(np.zeros((5, n_in + n_out)), n_in, np.zeros((n_out, n_out)), empty, empty, 1.0, 4)
    work = np.zeros(n_in + n_out, dtype=np.int64)
    threads = 3 if impl == "numba-threads" else None
    changed = stdp_update(topo, Plasticity(exc, inh, net, colsum, constants), t, i, len(t), work, threads)
    assert not work.any()  # left at 0 for the next call
    np.testing.assert_allclose(net, exc + inh)  # derived state kept in step
    np.testing.assert_allclose(colsum, (exc - inh).sum(axis=0), atol=1e-12)
    return exc, inh, changed


def test_single_pair_potentiation(apply):
    rule = StdpRule(s=0.05)
    exc, inh, changed = apply(rule, [10, 15], [0, 1], 1, 1)
    assert changed == 1
    assert exc[0, 0] == pytest.approx(sym(5.0, 0.05, 20.0, 18.0), rel=1e-12)
    assert inh[0, 0] == 0.0  # "same" update of a positive change is clipped at 0 for inhibitory weights
    exc, inh, _ = apply(rule, [10, 15], [0, 1], 1, 1, inh_sign=-1.0)
    assert inh[0, 0] == pytest.approx(-sym(5.0, 0.05, 20.0, 18.0), rel=1e-12)


def test_pre_after_post_same_for_symmetric_rule(apply):
    rule = StdpRule(s=0.05)
    a, _, _ = apply(rule, [10, 15], [0, 1], 1, 1)
    b, _, _ = apply(rule, [10, 15], [1, 0], 1, 1)  # post at 10, pre at 15: dt = -5
    assert a[0, 0] == pytest.approx(b[0, 0], rel=1e-12)


def test_depression_and_inhibitory_same_update(apply):
    rule = StdpRule(s=0.05)
    exc, inh, _ = apply(rule, [10, 35], [0, 1], 1, 1, exc=[[1.0]], inh=[[-1.0]])
    dw = sym(25.0, 0.05, 20.0, 18.0)
    assert dw < 0
    assert exc[0, 0] == pytest.approx(1.0 + dw, rel=1e-12)
    assert inh[0, 0] == pytest.approx(-1.0 + dw, rel=1e-12)


def test_outside_window_no_change(apply):
    rule = StdpRule(s=0.05)
    exc, inh, changed = apply(rule, [10, 41], [0, 1], 1, 1, exc=[[1.0]])
    assert changed == 0 and exc[0, 0] == 1.0
    exc, _, changed = apply(rule, [10, 40], [0, 1], 1, 1, exc=[[1.0]])  # |dt| = 30 is inside
    assert changed == 1 and exc[0, 0] == pytest.approx(1.0 + sym(30.0, 0.05, 20.0, 18.0))


def test_antisymmetric_kernel(apply):
    rule = StdpRule(kind="antisymmetric", s_a=0.03, s_b=0.02)
    exc, _, _ = apply(rule, [15, 10], [0, 1], 1, 1, exc=[[1.0]])  # post before pre: dt = -5
    assert exc[0, 0] == pytest.approx(1.0 - 0.03 * math.exp(-5 / 20), rel=1e-12)
    exc, _, _ = apply(rule, [10, 15], [0, 1], 1, 1, exc=[[1.0]])
    assert exc[0, 0] == pytest.approx(1.0 + 0.02 * math.exp(-5 / 20), rel=1e-12)


def test_all_versus_nearest_pairing(apply):
    rule_all = StdpRule(s=0.05, pairing="all")
    rule_near = StdpRule(s=0.05, pairing="nearest")
    p = lambda d: sym(d, 0.05, 20.0, 18.0)
    # two pre spikes in the potentiating part (dt = 5 and 3) of one post spike at 15
    raster = ([10, 12, 15], [0, 0, 1])
    a, _, _ = apply(rule_all, *raster, 1, 1)
    n, _, _ = apply(rule_near, *raster, 1, 1)
    assert a[0, 0] == pytest.approx(p(5) + p(3), rel=1e-12)
    assert n[0, 0] == pytest.approx(p(3), rel=1e-12)
    assert a[0, 0] > n[0, 0]
    # nearest pairs separately in the depressing part: pre at 10 (dt 25), 13 (dt 22), 32 (dt 3); post at 35
    raster = ([10, 13, 32, 35], [0, 0, 0, 1])
    a, _, _ = apply(rule_all, *raster, 1, 1, exc=[[1.0]])
    n, _, _ = apply(rule_near, *raster, 1, 1, exc=[[1.0]])
    assert a[0, 0] == pytest.approx(1.0 + p(3) + p(22) + p(25), rel=1e-12)
    assert n[0, 0] == pytest.approx(1.0 + p(3) + p(22), rel=1e-12)


def test_multiple_post_spikes_sum(apply):
    rule = StdpRule(s=0.05, pairing="all")
    p = lambda d: sym(d, 0.05, 20.0, 18.0)
    exc, _, _ = apply(rule, [10, 14, 50], [1, 0, 1], 1, 1, exc=[[1.0]])  # post 10 & 50, pre 14: dt -4, 36 (out)
    assert exc[0, 0] == pytest.approx(1.0 + p(4), rel=1e-12)


def test_clipping_at_bounds(apply):
    rule = StdpRule(s=0.5)
    exc, inh, _ = apply(rule, [10, 15], [0, 1], 1, 1, exc=[[3.9]], c_e=4.0, inh_sign=-1.0, inh=[[-3.9]], c_i=-4.0)
    assert exc[0, 0] == 4.0
    assert inh[0, 0] == -4.0
    exc, inh, _ = apply(rule, [10, 38], [0, 1], 1, 1, exc=[[0.01]], inh=[[-0.01]], inh_sign=-1.0)
    assert exc[0, 0] == 0.0  # depression clipped at 0
    assert inh[0, 0] == 0.0  # -dw > 0 clipped at 0


def test_multi_neuron_raster_indexing(apply):
    """Pairs are formed per (pre, post) pair of neurons; neurons that do not spike are untouched."""
    rule = StdpRule(s=0.05, pairing="all")
    p = lambda d: sym(d, 0.05, 20.0, 18.0)
    n_in, n_out = 3, 2
    # pre 0 @ 5, pre 2 @ 20; post (global 3 = out 0) @ 8, post (global 4 = out 1) @ 30
    exc, _, changed = apply(rule, [5, 8, 20, 30], [0, 3, 2, 4], n_in, n_out, exc=np.ones((3, 2)))
    expected = np.ones((3, 2))
    expected[0, 0] += p(3)
    expected[0, 1] += p(25)
    expected[2, 0] += p(-12)
    expected[2, 1] += p(10)
    np.testing.assert_allclose(exc, expected, rtol=1e-12)
    assert changed == 4


def test_budget_rescales_column(apply):
    rule = StdpRule(s=0.05)
    exc0 = np.array([[3.0], [3.0]])
    inh0 = np.array([[-1.0], [-1.0]])
    exc, inh, _ = apply(rule, [10, 15], [0, 2], 2, 1, exc=exc0, inh=inh0, budget=4.0)
    dw = sym(5.0, 0.05, 20.0, 18.0)
    pre_scale = np.array([3.0 + dw, 3.0, -1.0 + dw, -1.0])  # inh "same": -1 + dw
    scale = 4.0 / np.abs(pre_scale).sum()
    np.testing.assert_allclose([exc[0, 0], exc[1, 0], inh[0, 0], inh[1, 0]], pre_scale * scale, rtol=1e-12)
    assert np.abs(exc).sum() + np.abs(inh).sum() == pytest.approx(4.0)


def test_outgoing_budget_rescales_rows_of_spiking_inputs_only(apply):
    rule = StdpRule(s=0.05)
    exc0 = np.array([[3.0, 2.0], [3.0, 2.0]])
    inh0 = np.zeros((2, 2))
    # input 0 spikes at 10, output 0 (neuron 2) at 15; input 1 is silent
    exc, inh, _ = apply(rule, [10, 15], [0, 2], 2, 2, exc=exc0, inh=inh0, row_budget=4.0)  # inh stays 0 (clipped)
    dw = sym(5.0, 0.05, 20.0, 18.0)
    row = np.array([3.0 + dw, 2.0])
    np.testing.assert_allclose(exc[0], row * 4.0 / row.sum(), rtol=1e-12)
    assert np.abs(exc[0]).sum() + np.abs(inh[0]).sum() == pytest.approx(4.0)
    np.testing.assert_array_equal(exc[1], [3.0, 2.0])  # a silent input is not touched, even above the cap


@pytest.mark.parametrize("pairing", ["nearest", "all"])
@pytest.mark.parametrize("seed", range(4))
def test_numpy_rule_equals_kernel_on_random_rasters(pairing, seed):
    """Dense random rasters (several spikes per neuron in the window), budgets binding: the two implementations
    agree on every weight (the changes are summed in the same order; the budgets' rescaling to 1e-12)."""
    rng = np.random.default_rng(seed)
    n_in, n_out, steps = 12, 5, 80
    spikes = sorted({(int(t), int(i)) for t, i in zip(rng.integers(0, steps, 300), rng.integers(0, n_in + n_out, 300))})
    t, i = (list(x) for x in zip(*spikes))
    rule = StdpRule(s=0.3, pairing=pairing, kind="symmetric" if seed % 2 else "antisymmetric")
    exc0 = rng.uniform(0, 2.0, (n_in, n_out))
    inh0 = -rng.uniform(0, 2.0, (n_in, n_out))
    kw = {"exc": exc0, "inh": inh0, "c_e": 2.0, "c_i": -2.0, "inh_sign": -1.0, "budget": 30.0, "row_budget": 12.0}
    ek, ik, ck = run_rule("numba", rule, t, i, n_in, n_out, **kw)
    en, in_, cn = run_rule("numpy", rule, t, i, n_in, n_out, **kw)
    e3, i3, c3 = run_rule("numba-threads", rule, t, i, n_in, n_out, **kw)
    assert ck == cn == c3 > 0
    np.testing.assert_array_equal(e3, ek)  # the parts on threads: the same bits
    np.testing.assert_array_equal(i3, ik)
    np.testing.assert_allclose(en, ek, rtol=0, atol=1e-12)
    np.testing.assert_allclose(in_, ik, rtol=0, atol=1e-12)
    assert not np.allclose(ek, exc0)  # the rule did something
