"""Izhikevich neuron (eqs. update_v, update_u, reset), bifurcation analysis (§II-F) and the engine.

Theory used below, for dv/dt = 0.04 v^2 + 5 v + 140 - u + I, du/dt = a (b v - u):
* equilibria lie on u = b v with 0.04 v^2 + (5 - b) v + 140 + I = 0; they merge (saddle-node)
  at I* = (5 - b)^2 / 0.16 - 140, at v_sn = -(5 - b) / 0.08;
* the Jacobian [[0.08 v + 5, -1], [a b, -a]] has trace 0 (Andronov-Hopf, when det > 0) at
  v_h = (a - 5) / 0.08; if v_h < v_sn this happens on the stable (lower) branch, at
  I_h = -(0.04 v_h^2 + (5 - b) v_h + 140) < I*.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from networks import FAST, N_PER, OUT, tiny_spec

from dmsnn.engine import Raster, SpikeMonitor, Weights
from dmsnn.engine.kernels import Topology, run_steps
from dmsnn.model import InhibitionSpec, IzhikevichParams, NetworkSpec, StdpRule, SynapseSpec
from dmsnn.model.layouts import SeparateLayout, Task
from dmsnn.model.neurons import SPIKE_THRESHOLD_MV

PAPER_INTEGRATOR = IzhikevichParams(0.02, -0.1, -55.0, 6.0)


def hopf_current(p: IzhikevichParams) -> float:
    v_h = (p.a - 5.0) / 0.08
    return -(0.04 * v_h**2 + (5.0 - p.b) * v_h + 140.0)


# ---------------------------------------------------------------- closed forms


def test_bifurcation_current_closed_form():
    assert FAST.bifurcation_current == pytest.approx(4.0, abs=1e-12)
    assert IzhikevichParams(0.02, 0.15, -55, 6).bifurcation_current == pytest.approx(7.015625, abs=1e-12)
    assert PAPER_INTEGRATOR.bifurcation_current == pytest.approx(5.1**2 / 0.16 - 140.0)


@pytest.mark.parametrize("p", [FAST, OUT, PAPER_INTEGRATOR, IzhikevichParams(0.02, 0.25, -65, 2)])
def test_bifurcation_current_is_double_root(p):
    """Independent check with numpy.roots: two real equilibria just below I*, none just above."""
    i_star = p.bifurcation_current
    below = np.roots([0.04, 5.0 - p.b, 140.0 + i_star - 1e-6])
    above = np.roots([0.04, 5.0 - p.b, 140.0 + i_star + 1e-6])
    assert np.all(np.isreal(below)) and abs(below[0] - below[1]) > 0
    assert np.all(np.abs(np.imag(above)) > 0)
    at = np.roots([0.04, 5.0 - p.b, 140.0 + i_star])
    assert abs(at[0] - at[1]) < 1e-5


@pytest.mark.parametrize("p", [FAST, OUT, PAPER_INTEGRATOR])
def test_resting_state_is_stable_equilibrium(p):
    v, u = p.resting_state
    assert 0.04 * v * v + 5 * v + 140 - u == pytest.approx(0.0, abs=1e-9)  # v-nullcline, I = 0
    assert p.a * (p.b * v - u) == pytest.approx(0.0, abs=1e-12)  # u-nullcline
    jac = np.array([[0.08 * v + 5.0, -1.0], [p.a * p.b, -p.a]])
    assert np.all(np.linalg.eigvals(jac).real < 0)  # the attractor, not the saddle
    assert v < -(5.0 - p.b) / 0.08


def test_fast_spiking_resting_state_value():
    # 0.04 v^2 + 4.8 v + 140 = 0 -> v = -70 or -50; rest is -70
    assert FAST.resting_state == pytest.approx((-70.0, -14.0))


def test_hopf_currents():
    assert hopf_current(FAST) == pytest.approx(3.9375)
    assert hopf_current(OUT) == pytest.approx(6.9100, abs=1e-4)
    for p in (FAST, OUT):
        v_h = (p.a - 5) / 0.08
        assert v_h < -(5 - p.b) / 0.08  # on the stable branch: Hopf precedes the saddle-node
        assert p.a * (p.b - p.a) > 0  # det > 0 at the Hopf point
        assert hopf_current(p) < p.bifurcation_current


# ---------------------------------------------------------------- single neurons through the kernel


def simulate(p: IzhikevichParams, currents, n_steps: int = 2000, v0=None, u0=None):
    """Independent neurons under constant currents, through the engine kernel."""
    cur = np.atleast_1d(np.asarray(currents, dtype=float)).copy()
    n = cur.size
    rv, ru = p.resting_state
    v = np.full(n, rv if v0 is None else v0)
    u = np.full(n, ru if u0 is None else u0)
    syn = np.zeros(n)
    params = np.ascontiguousarray(np.repeat(np.array([[p.a], [p.b], [p.c], [p.d], [SPIKE_THRESHOLD_MV]]), n, axis=1))
    spk_t = np.empty(n_steps * n, np.int64)
    spk_i = np.empty(n_steps * n, np.int64)
    empty = np.empty(0, np.int64)
    net = Topology(params, n, np.zeros((0, 0)), empty, empty, 1.0, 4)  # n unconnected neurons
    scratch = np.empty(n_steps * n, np.int64)
    ns = run_steps(net, v, u, syn, cur, n_steps, np.zeros((n, 0)), spk_t, spk_i, np.full(n, np.nan), scratch, None)
    return spk_t[:ns].copy(), spk_i[:ns].copy(), v, u


def reference_trace(p: IzhikevichParams, current: float, n_steps: int, dt=1.0, substeps=4):
    """Plain-Python NeMo scheme from the kernel docs: Euler sub-steps of v (stop at 30 mV),
    one Euler step of u with the new v, then reset v <- c, u <- u + d."""
    v, u = p.resting_state
    h = dt / substeps
    vs, us, spikes = [], [], []
    for t in range(n_steps):
        for _ in range(substeps):
            if v < 30.0:
                v = v + h * ((0.04 * v + 5.0) * v + 140.0 - u + current)  # same algebra as the ODE
        u = u + dt * p.a * (p.b * v - u)
        if v >= 30.0:
            v = p.c
            u = u + p.d
            spikes.append(t)
        vs.append(v)
        us.append(u)
    return np.array(vs), np.array(us), spikes


def sustained(p: IzhikevichParams, current: float) -> bool:
    t, _, _, _ = simulate(p, current, 2000)
    return int(np.sum(t >= 1000)) >= 2  # still spiking in the second second: not an onset transient


def rheobase(p: IzhikevichParams) -> float:
    lo, hi = 0.5 * p.bifurcation_current, 2.0 * p.bifurcation_current
    assert not sustained(p, lo) and sustained(p, hi)
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        if sustained(p, mid):
            hi = mid
        else:
            lo = mid
    return hi


@pytest.mark.parametrize("p,current", [(FAST, 4.5), (FAST, 10.0), (OUT, 7.5), (OUT, 0.0), (OUT, 20.0)])
def test_kernel_matches_reference_scheme(p, current):
    steps = 300
    vs, us, spikes = [], [], []
    rv, ru = p.resting_state
    v, u = rv, ru
    for t in range(steps):  # step the kernel one step at a time to see every state
        st, _, vv, uu = simulate(p, current, 1, v0=v, u0=u)
        v, u = float(vv[0]), float(uu[0])
        vs.append(v)
        us.append(u)
        if st.size:
            spikes.append(t)
    ref_v, ref_u, ref_spikes = reference_trace(p, current, steps)
    assert spikes == ref_spikes
    np.testing.assert_allclose(vs, ref_v, rtol=0, atol=1e-9)
    np.testing.assert_allclose(us, ref_u, rtol=0, atol=1e-9)
    # the one-shot run gives the same spikes and final state as stepping
    t_all, _, v_end, u_end = simulate(p, current, steps)
    assert list(t_all) == ref_spikes
    assert v_end[0] == pytest.approx(ref_v[-1], abs=1e-9) and u_end[0] == pytest.approx(ref_u[-1], abs=1e-9)


@pytest.mark.parametrize("p", [FAST, OUT])
def test_spike_reset(p):
    v, u = p.resting_state
    n_spikes = 0
    for _ in range(400):
        st, _, vv, uu = simulate(p, 3.0 * p.bifurcation_current, 1, v0=v, u0=u)
        if st.size:
            n_spikes += 1
            assert vv[0] == p.c  # exactly the reset potential
            # u jumped by d on top of the Euler recovery step evaluated at the peak (>= 30 mV)
            assert uu[0] - u >= p.d + p.a * (p.b * SPIKE_THRESHOLD_MV - u) - 1e-9
        else:
            assert vv[0] < SPIKE_THRESHOLD_MV
        v, u = float(vv[0]), float(uu[0])
    assert n_spikes >= 3


@pytest.mark.parametrize("p", [FAST, OUT])
def test_silent_below_and_firing_above(p):
    i_star = p.bifurcation_current
    t, i, v, _ = simulate(p, [0.0, 0.5 * i_star, 0.75 * i_star, 2.0 * i_star], 2000)
    counts = np.bincount(i, minlength=4)
    assert counts[0] == 0 and counts[1] == 0 and counts[2] == 0
    assert counts[3] >= 10
    late = np.bincount(i[t >= 1000], minlength=4)
    assert late[3] >= 5  # tonic, not a single onset spike
    # the silent neurons sit at the lower equilibrium of their current
    for k, frac in ((1, 0.5), (2, 0.75)):
        v_eq = min(np.roots([0.04, 5.0 - p.b, 140.0 + frac * i_star]).real)
        assert v[k] == pytest.approx(v_eq, abs=1e-3)


def test_rheobase_fast_spiking_near_saddle_node():
    """Input neuron (a=0.1, b=0.2): I* = 4 (saddle-node), I_h = 3.9375 (Hopf) lies 1.6 % below.

    Above I* there is no equilibrium at all (the Euler map has the ODE's fixed points), so the
    onset cannot exceed I*. Just below I_h the Hopf is subcritical: a stable limit cycle
    coexists with the rest state and the step from the I = 0 rest state can land on it, so the
    onset may sit a little below I_h. Both bounds are within a few percent of I*.
    (Measured with this engine: ~3.865, i.e. 3.4 % below I*.)
    """
    i_star = FAST.bifurcation_current
    onset = rheobase(FAST)
    assert onset <= i_star * (1 + 1e-3)
    assert abs(onset - i_star) / i_star <= 0.05


def test_rheobase_output_neuron_between_hopf_and_saddle_node():
    """Output neuron (a=0.02, b=0.15): I_h = 6.910 < I* = 7.016.

    Theory: the rest state loses stability at the Andronov-Hopf current and disappears at I*;
    so the onset lies in [I_h, I*] up to the width of the subcritical bistable band below I_h
    and the O(dt) shift of the discretised Hopf point (allow 2 % below I_h).
    (Measured with this engine: ~6.895, 0.2 % below I_h.)
    """
    i_star = OUT.bifurcation_current
    i_h = hopf_current(OUT)
    onset = rheobase(OUT)
    assert i_h * (1 - 0.02) <= onset <= i_star * (1 + 1e-3)
    # the paper's I* is the right scale for the onset (within 3 %)
    assert abs(onset - i_star) / i_star < 0.03


# ---------------------------------------------------------------- Simulator on a tiny network


def random_values(rng) -> dict[str, float]:
    return {"theta1": rng.uniform(0, 1), "xdot1": rng.uniform(-1, 1), "thetadot1": rng.uniform(-2, 2)}


def training_current(spec: NetworkSpec, values) -> np.ndarray:
    """External current of one training sample, shape (n_neurons,) (values given as 1-sample arrays)."""
    vals = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in values.items()}
    return np.concatenate(
        [np.asarray(spec.input_currents(vals)).reshape(-1), np.asarray(spec.teacher_currents(vals)).reshape(-1)]
    )


def pulse_response(p: IzhikevichParams, w: float, dt: float = 1.0, substeps: int = 4) -> float:
    """Change of v after one step of an extra current w, for a neuron at rest (I = 0).

    Linearising the v sub-steps about rest, lam = df/dv = 0.08 v_rest + 5, each Euler sub-step
    maps dv -> dv (1 + lam h) + h w, so after the step dv = h w sum_k (1 + lam h)^k.
    (u only moves after the v sub-steps, so it does not enter this step.)
    """
    h = dt / substeps
    lam = 0.08 * p.resting_state[0] + 5.0
    return h * w * sum((1.0 + lam * h) ** k for k in range(substeps))


def test_tiny_spec_layout():
    spec = tiny_spec()
    assert spec.n_inputs == 16 and spec.n_outputs == 8 and spec.n_neurons == 24
    assert spec.slices["thetadot1"] == slice(16, 24)
    vals = {"theta1": 0.5, "xdot1": 0.0, "thetadot1": 1.0}
    cur = training_current(spec, vals)
    assert cur.shape == (24,)
    # current = drive multiple * I* of the bundle's neuron * alpha_i (centres k/7, sigma = 1.5/7)
    alpha = np.exp(-((0.5 - np.linspace(0, 1, 8)) ** 2) / (2 * (1.5 / 7) ** 2))
    np.testing.assert_allclose(cur[:8], spec.drive.input_current * FAST.bifurcation_current * alpha, rtol=1e-12)
    alpha_out = np.exp(-((1.0 - np.linspace(-2, 2, 8)) ** 2) / (2 * (1.5 * 4 / 7) ** 2))
    np.testing.assert_allclose(cur[16:], spec.drive.teacher_current * OUT.bifurcation_current * alpha_out, rtol=1e-12)


def test_determinism_bit_for_bit(Simulator):
    spec = tiny_spec(stdp=StdpRule(s=0.05))
    a, b = Simulator(spec), Simulator(spec)
    rng = np.random.default_rng(1)
    for _ in range(15):
        ext = training_current(spec, random_values(rng))
        ra = a.run(ext, 80, learn=True)
        rb = b.run(ext, 80, learn=True)
        np.testing.assert_array_equal(ra.steps, rb.steps)
        np.testing.assert_array_equal(ra.neurons, rb.neurons)
    np.testing.assert_array_equal(a.weights.exc, b.weights.exc)
    np.testing.assert_array_equal(a.weights.inh, b.weights.inh)
    np.testing.assert_array_equal(a.state.v, b.state.v)
    assert np.any(a.weights.exc != 0)  # learning did something


def test_reset_restores_state(Simulator):
    spec = tiny_spec()
    sim = Simulator(spec, monitor=SpikeMonitor())
    ext = training_current(spec, {"theta1": 0.3, "xdot1": 0.2, "thetadot1": -1.0})
    v0, u0 = sim.state.v, sim.state.u
    r1 = sim.run(ext, 150)
    assert r1.steps.size > 0 and sim.step_count == 150 and sim.monitor.steps.size == r1.steps.size
    assert not np.array_equal(sim.state.v, v0)
    sim.reset()
    np.testing.assert_array_equal(sim.state.v, v0)
    np.testing.assert_array_equal(sim.state.u, u0)
    np.testing.assert_array_equal(sim.state.pending, 0.0)
    assert sim.step_count == 0 and sim.monitor.steps.size == 0
    # resting state per bundle
    np.testing.assert_allclose(sim.state.v[:16], FAST.resting_state[0])
    np.testing.assert_allclose(sim.state.v[16:], OUT.resting_state[0])
    r2 = sim.run(ext, 150)
    np.testing.assert_array_equal(r1.steps, r2.steps)
    np.testing.assert_array_equal(r1.neurons, r2.neurons)


def test_reset_keeps_learned_weights_and_matches_fresh_simulator(Simulator):
    spec = tiny_spec(stdp=StdpRule(s=0.05))
    sim = Simulator(spec)
    rng = np.random.default_rng(2)
    for _ in range(5):
        sim.run(training_current(spec, random_values(rng)), 80, learn=True)
    learned = sim.weights.copy()
    sim.reset()
    np.testing.assert_array_equal(sim.weights.exc, learned.exc)
    fresh = Simulator(spec, weights=learned)
    ext = training_current(spec, random_values(rng))
    ra, rb = sim.run(ext, 100), fresh.run(ext, 100)
    np.testing.assert_array_equal(ra.steps, rb.steps)
    np.testing.assert_array_equal(ra.neurons, rb.neurons)


def test_split_runs_equal_one_run(Simulator):
    """Pending synaptic pulses carry over between run() calls."""
    spec = tiny_spec(synapses=SynapseSpec(initial_e=1.0, initial_i=-0.2))
    ext = training_current(spec, {"theta1": 0.6, "xdot1": -0.3, "thetadot1": 0.5})
    one = Simulator(spec)
    whole = one.run(ext, 120)
    split = Simulator(spec, monitor=SpikeMonitor())
    for n in (1, 7, 40, 72):
        split.run(ext, n)
    np.testing.assert_array_equal(split.monitor.steps, whole.steps)
    np.testing.assert_array_equal(split.monitor.neurons, whole.neurons)
    np.testing.assert_array_equal(split.state.v, one.state.v)


@pytest.mark.parametrize("update", ["same", "opposite"])
def test_weight_bounds_invariant(Simulator, update):
    c_e, c_i, budget = 2.0, -1.5, 6.0
    spec = tiny_spec(
        synapses=SynapseSpec(c_e=c_e, c_i=c_i, inhibitory_update=update, incoming_budget=budget),
        stdp=StdpRule(s=0.2),
    )
    sim = Simulator(spec)
    rng = np.random.default_rng(3)
    max_col = 0.0
    for _ in range(12):  # 12 engine calls of 10 iterations: the bounds hold after every call
        batch = [training_current(spec, random_values(rng)) * rng.uniform(0.5, 1.5) for _ in range(10)]
        sim.train(np.array(batch), 80)
        exc, inh = sim.weights.exc, sim.weights.inh
        assert np.all(exc >= 0.0) and np.all(exc <= c_e)
        assert np.all(inh >= c_i) and np.all(inh <= 0.0)
        cols = np.abs(exc).sum(axis=0) + np.abs(inh).sum(axis=0)
        assert np.all(cols <= budget + 1e-9)
        max_col = max(max_col, cols.max())
    assert max_col > 0.9 * budget  # the budget actually bound


def test_weight_clipping_without_budget(Simulator):
    spec = tiny_spec(synapses=SynapseSpec(c_e=1.0, c_i=-1.0, incoming_budget=None), stdp=StdpRule(s=0.3))
    sim = Simulator(spec)
    rng = np.random.default_rng(4)
    sim.train(np.array([training_current(spec, random_values(rng)) for _ in range(60)]), 80)
    assert sim.weights.exc.max() == 1.0  # saturated at c_e
    assert np.all((sim.weights.exc >= 0) & (sim.weights.exc <= 1.0))
    assert np.all((sim.weights.inh >= -1.0) & (sim.weights.inh <= 0.0))


def _states(Simulator, spec: NetworkSpec, weights: Weights, ext: np.ndarray, stops: list[int]):
    """Run under constant ``ext`` to each step count in ``stops``; the state (v) at each, and every spike (step, i)."""
    sim = Simulator(spec, weights=weights)
    vs, spikes, done = [], [], 0
    for stop in stops:
        r = sim.run(ext, stop - done)
        spikes.extend((done + int(t), int(i)) for t, i in zip(r.steps, r.neurons))
        vs.append(sim.state.v)
        done = stop
    return vs, spikes


@pytest.mark.parametrize("w_exc,w_inh", [(5.0, 0.0), (0.0, -5.0), (3.0, -1.0)])
def test_synaptic_pulse_one_step_delay(Simulator, w_exc, w_inh):
    spec = tiny_spec()
    ext = np.zeros(spec.n_neurons)
    ext[0] = 2.0 * FAST.bifurcation_current
    post = 3
    zero = Weights.initial(spec)
    hand = Weights.initial(spec)
    hand.exc[0, post] = w_exc
    hand.inh[0, post] = w_inh
    _, spikes0 = _states(Simulator, spec, zero, ext, [80])
    pre_spikes = [t for t, i in spikes0 if i == 0]
    assert pre_spikes, "driven input neuron must spike"
    ts = pre_spikes[0]
    assert all(i == 0 for _, i in spikes0)  # nothing else spikes
    stops = [ts + 1, ts + 2, 80]  # after the spike step, after the next one, and at the end
    v0, _ = _states(Simulator, spec, zero, ext, stops)
    v1, spikes1 = _states(Simulator, spec, hand, ext, stops)
    j = spec.n_inputs + post
    # identical up to and including the spike step, different right after it
    np.testing.assert_array_equal(v0[0], v1[0])
    diff = v1[1] - v0[1]
    assert diff[j] != 0.0
    assert np.all(np.delete(diff, j) == 0.0)
    assert diff[j] == pytest.approx(pulse_response(OUT, w_exc + w_inh), rel=0.05)
    assert np.sign(diff[j]) == np.sign(w_exc + w_inh)
    # input neurons never feel the output
    np.testing.assert_array_equal(v0[2][: spec.n_inputs], v1[2][: spec.n_inputs])
    assert [s for s in spikes1 if s[1] < spec.n_inputs] == spikes0


def test_net_zero_pair_is_no_pulse(Simulator):
    spec = tiny_spec()
    ext = np.zeros(spec.n_neurons)
    ext[0] = 8.0
    hand = Weights.initial(spec)
    hand.exc[0, 2] = 2.5
    hand.inh[0, 2] = -2.5
    stops = [20, 40, 60]
    v0, s0 = _states(Simulator, spec, Weights.initial(spec), ext, stops)
    v1, s1 = _states(Simulator, spec, hand, ext, stops)
    assert s0 and s0 == s1
    np.testing.assert_array_equal(np.array(v0), np.array(v1))


def test_lateral_inhibition_pulse(Simulator):
    gain = 3.0
    on = tiny_spec(inhibition=InhibitionSpec(sigma_n=0.1, gain=gain))
    off = tiny_spec(inhibition=InhibitionSpec(sigma_n=0.1, gain=0.0))
    ext = np.zeros(on.n_neurons)
    ext[on.n_inputs] = 2.0 * OUT.bifurcation_current  # first output neuron
    w = Weights.initial(on)
    _, sp_on = _states(Simulator, on, w, ext, [120])
    _, sp_off = _states(Simulator, off, w, ext, [120])
    assert sp_on and sp_on == sp_off
    ts = sp_on[0][0]
    v_on, _ = _states(Simulator, on, w, ext, [ts + 1, ts + 2])
    v_off, _ = _states(Simulator, off, w, ext, [ts + 1, ts + 2])
    np.testing.assert_array_equal(v_on[0], v_off[0])
    diff = v_on[1] - v_off[1]
    assert diff[on.n_inputs] == 0.0  # no self-inhibition
    lat = on.lateral_matrix()
    for k in range(1, N_PER):
        expected = gain * (math.exp(-(k**2) / (0.1 * N_PER) ** 2) - 1.0)
        assert lat[0, k] == pytest.approx(expected)
        assert diff[on.n_inputs + k] == pytest.approx(pulse_response(OUT, expected), rel=0.05)
    np.testing.assert_array_equal(diff[: on.n_inputs], 0.0)


def test_train_equals_run_with_learning(Simulator):
    """``Simulator.train`` is documented as equal to ``run(row, n_steps, learn=True)`` per row."""
    spec = tiny_spec(stdp=StdpRule(s=0.05), synapses=SynapseSpec(incoming_budget=10.0))
    rng = np.random.default_rng(5)
    batch = np.array([training_current(spec, random_values(rng)) for _ in range(12)])
    a, b = Simulator(spec), Simulator(spec)
    counts = a.train(batch, 80)
    expected = np.array([b.run(row, 80, learn=True).counts(spec.n_neurons) for row in batch])
    np.testing.assert_array_equal(counts, expected)
    np.testing.assert_array_equal(a.weights.exc, b.weights.exc)
    np.testing.assert_array_equal(a.weights.inh, b.weights.inh)
    np.testing.assert_array_equal(a.state.v, b.state.v)
    assert a.step_count == b.step_count == 12 * 80


@pytest.mark.parametrize("budgets", [(10.0, None), (None, 3.0)])
def test_a_training_iteration_changes_only_the_lines_of_neurons_that_spiked(Simulator, budgets):
    """What online learning relies on: syncing the lines ``lines_changed_by`` names (the rows of inputs that
    spiked and, under a per-output budget, the columns of outputs that spiked) with ``set_weight_lines``
    reproduces the learner's weights exactly, and the synced simulator then runs and learns as one given the
    full weights would."""
    incoming, outgoing = budgets
    spec = tiny_spec(stdp=StdpRule(s=0.05), synapses=SynapseSpec(incoming_budget=incoming, outgoing_budget=outgoing))
    rng = np.random.default_rng(7)
    learner = Simulator(spec)
    synced = Simulator(spec)
    for _ in range(8):
        rows, cols = learner.lines_changed_by(learner.train(training_current(spec, random_values(rng))[None], 80))
        assert (len(cols) > 0) == bool(incoming)
        w = learner.weights
        synced.set_weight_lines(rows, Weights(w.exc[rows], w.inh[rows]), cols, Weights(w.exc[:, cols], w.inh[:, cols]))
        np.testing.assert_array_equal(synced.weights.exc, learner.weights.exc)
        np.testing.assert_array_equal(synced.weights.inh, learner.weights.inh)
    assert 0 < len(rows) < spec.n_inputs  # a real subset was synced
    fresh = Simulator(spec, weights=learner.weights.copy())
    ext = training_current(spec, random_values(rng))
    ra, rb = synced.run(ext, 80, learn=True), fresh.run(ext, 80, learn=True)
    np.testing.assert_array_equal(ra.neurons, rb.neurons)
    np.testing.assert_allclose(synced.weights.exc, fresh.weights.exc, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="rows"):
        synced.set_weight_lines(
            np.array([spec.n_inputs]), Weights(w.exc[:1], w.inh[:1]), cols, Weights(w.exc[:, cols], w.inh[:, cols])
        )


@pytest.mark.parametrize("budgets", [(10.0, None), (None, 3.0)])
def test_copying_weight_lines_from_a_learner_equals_setting_them_scaled(Simulator, budgets):
    """``copy_weight_lines`` (online learning's sync, one pass on the Numba backend) gives the weights that
    ``set_weight_lines`` with the learner's lines x scale gives, bit for bit, and refuses a bad scale or size."""
    incoming, outgoing = budgets
    spec = tiny_spec(stdp=StdpRule(s=0.05), synapses=SynapseSpec(incoming_budget=incoming, outgoing_budget=outgoing))
    rng = np.random.default_rng(11)
    learner, copied, set_ = Simulator(spec), Simulator(spec), Simulator(spec)
    for _ in range(5):
        rows, cols = learner.lines_changed_by(learner.train(training_current(spec, random_values(rng))[None], 80))
        w = learner.weights
        set_.set_weight_lines(
            rows,
            Weights(3.0 * w.exc[rows], 3.0 * w.inh[rows]),
            cols,
            Weights(3.0 * w.exc[:, cols], 3.0 * w.inh[:, cols]),
        )
        copied.copy_weight_lines(learner, rows, cols, 3.0)
        np.testing.assert_array_equal(copied.weights.exc, set_.weights.exc)
        np.testing.assert_array_equal(copied.weights.inh, set_.weights.inh)
        np.testing.assert_array_equal(copied.weights.exc, 3.0 * learner.weights.exc)
    ext = training_current(spec, random_values(rng))
    np.testing.assert_array_equal(copied.run(ext, 80).neurons, set_.run(ext, 80).neurons)
    for scale in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match="scale must be a finite number > 0"):
            copied.copy_weight_lines(learner, rows, cols, scale)
    with pytest.raises(ValueError, match="cols must be neuron indices"):
        copied.copy_weight_lines(learner, rows, np.array([spec.n_outputs]))
    with pytest.raises(ValueError, match="source must have"):
        ranges = {"theta1": (0.0, 1.0), "xdot1": (-1.0, 1.0), "thetadot1": (-2.0, 2.0)}
        bigger = SeparateLayout(Task.differential_map(1, 1), N_PER + 2, 1.5, N_PER + 2, 1.5)
        copied.copy_weight_lines(Simulator(NetworkSpec(bigger.bundles(ranges, FAST, OUT))), rows, cols)


def test_run_argument_validation(Simulator):
    spec = tiny_spec()
    sim = Simulator(spec)
    with pytest.raises(ValueError):
        sim.run(np.zeros(spec.n_neurons - 1), 10)
    bad = np.zeros(spec.n_neurons)
    bad[3] = np.nan
    with pytest.raises(ValueError):
        sim.run(bad, 10)
    with pytest.raises(ValueError):
        Simulator(spec, weights=Weights(np.zeros((2, 2)), np.zeros((2, 2))))


def test_raster_counts():
    r = Raster(np.array([0, 3, 3, 7]), np.array([1, 0, 1, 2]))
    np.testing.assert_array_equal(r.counts(4), [1, 2, 1, 0])
    np.testing.assert_array_equal(r.counts(4, from_step=3), [1, 1, 1, 0])


def test_make_simulator_is_the_factory_and_names_its_backends():
    from dmsnn.engine import BackendUnavailable, backend_class, make_simulator

    spec = tiny_spec()
    monitor = SpikeMonitor()
    sim = make_simulator(spec, monitor=monitor)
    assert isinstance(sim, backend_class("numba")) and sim.monitor is monitor and sim.backend == "numba"
    with pytest.raises(ValueError, match=r"backend must be one of \['brian2', 'numba'\], got 'nest'"):
        make_simulator(spec, backend="nest")
    assert issubclass(BackendUnavailable, Exception)


def test_monitor_keeps_spikes_before_until_step_and_train_matches_run(Simulator):
    """A monitor bounded by until_step records training's first iterations, and recording changes nothing."""
    spec = tiny_spec(stdp=StdpRule(s=0.05))
    rng = np.random.default_rng(4)
    batch = np.array([training_current(spec, random_values(rng)) for _ in range(5)])
    plain = Simulator(spec)
    counts = plain.train(batch, 80)
    watched = Simulator(spec, monitor=SpikeMonitor(until_step=2 * 80 + 10))
    np.testing.assert_array_equal(watched.train(batch, 80), counts)
    np.testing.assert_array_equal(watched.weights.exc, plain.weights.exc)
    steps = watched.monitor.steps
    assert steps.max() < 170 and np.all(np.diff(steps) >= 0)
    first_two = np.bincount(watched.monitor.neurons[steps < 160], minlength=spec.n_neurons)
    np.testing.assert_array_equal(first_two, counts[:2].sum(axis=0))
    with pytest.raises(ValueError, match="until_step"):
        SpikeMonitor(until_step=-1)


def test_run_sequence_equals_one_run_per_row(Simulator):
    """``run_sequence`` (Brian2: one Network.run with a network operation) is ``run`` per row, learning included."""
    spec = tiny_spec(stdp=StdpRule(s=0.05))
    rng = np.random.default_rng(6)
    rows = np.array([training_current(spec, random_values(rng)) for _ in range(6)])
    seq, one = Simulator(spec), Simulator(spec)
    raster = seq.run_sequence(rows, 20, learn=True)
    parts = [one.run(row, 20, learn=True) for row in rows]
    np.testing.assert_array_equal(raster.steps, np.concatenate([p.steps + 20 * k for k, p in enumerate(parts)]))
    np.testing.assert_array_equal(raster.neurons, np.concatenate([p.neurons for p in parts]))
    np.testing.assert_array_equal(seq.weights.exc, one.weights.exc)
    assert seq.step_count == one.step_count == 120
