"""Tuning rules (C_E from I*, S for Itr*) and the automated Algorithm 1."""

import numpy as np
import pytest

from dmsnn.config import dumps_toml, load_config
from dmsnn.model.neurons import IzhikevichParams
from dmsnn.robots import make_robot
from dmsnn.settings_tree import load_settings
from dmsnn.training.trainer import make_samples, prepare
from dmsnn.tuning.algorithm1 import TuneSettings, step_config, tune
from dmsnn.tuning.responses import fi_curve
from dmsnn.tuning.rules import current_for_rate, excitatory_bound, input_spike_rate, learning_rate


@pytest.fixture(scope="module")
def setup():
    cfg = load_config("planar2dof")
    robot = make_robot(cfg["robot"])
    samples = make_samples(load_settings(cfg), robot, 3000, np.random.default_rng(0))
    prepared = prepare(load_settings(cfg), robot.joint_ranges_rad, samples)
    return cfg, prepared.spec, prepared.values


def test_current_for_rate_inverts_fi_curve():
    p = IzhikevichParams(0.02, 0.15, -55, 6)
    i = current_for_rate(p, 15.0)
    assert fi_curve(p, [i])[0] >= 15.0
    assert fi_curve(p, [i - 0.2])[0] < 15.0


def test_input_rate_counts_active_neurons(setup):
    _, spec, _ = setup
    r = input_spike_rate(spec)
    # four bundles; each has a handful of neurons above I* firing at tens to ~150 Hz
    assert 4 * 0.1 < r < 4 * 1.5


def test_excitatory_bound_formula(setup):
    _, spec, _ = setup
    ce = excitatory_bound(spec, target_rate_hz=15.0, rho=0.5)
    assert ce["c_e"] == pytest.approx((ce["i_target"] - ce["bias"]) / (0.5 * ce["input_rate_per_ms"]))
    assert 2.0 < ce["c_e"] < 8.0  # same order as the paper's C_E = 4
    assert excitatory_bound(spec, target_rate_hz=30.0)["c_e"] > ce["c_e"]  # faster target, stronger synapses


def test_learning_rate_scales_inversely_with_itr(setup):
    _, spec, values = setup
    a = learning_rate(spec, values, 3000, 4.0)
    b = learning_rate(spec, values, 6000, 4.0)
    assert b.s == pytest.approx(a.s / 2)
    assert 0.001 < a.s < 0.02  # consistent with the engine's working range (the preset uses 0.005)


def test_step_config_applies_rules(setup):
    cfg, _, _ = setup
    new, info = step_config(cfg, 0.1, TuneSettings())
    assert new["network"]["output_neuron"]["b"] == 0.1
    assert new["network"]["synapses"]["c_i"] == -new["network"]["synapses"]["c_e"]
    assert new["network"]["stdp"]["s"] == info["s"]
    assert info["analysis"]["I_star"] == pytest.approx((5 - 0.1) ** 2 / 0.16 - 140)


@pytest.mark.slow
def test_algorithm1_improves_on_the_integrator_start():
    cfg = load_config("planar2dof", ["training.iterations=2000"])
    res = tune(cfg, TuneSettings(b_start=0.05, b_step=0.1, max_steps=2, e_th=0.0, servo_targets=4), progress=False)
    assert [e["b"] for e in res.log] == [0.05, 0.15]
    xis = [e["xi"] for e in res.log]
    assert res.best_step == int(np.argmin(xis))
    assert res.config["network"]["output_neuron"]["b"] == res.log[res.best_step]["b"]
    assert res.log[1]["success_rate"] > res.log[0]["success_rate"]


def test_tuned_config_round_trips_through_toml(tmp_path, setup):
    cfg, _, _ = setup
    new, _ = step_config(cfg, 0.15, TuneSettings())
    path = tmp_path / "tuned.toml"
    path.write_text(dumps_toml(new))
    assert load_config(path) == new
