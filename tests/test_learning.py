"""End-to-end learning on a small real case with fixed seeds, and training invariants."""

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.experiments.evaluate import servo_report
from dmsnn.training import train

SERVO = {"targets": 5, "repeats": 1, "seed": 7}


@pytest.fixture(scope="module")
def run():
    return train(load_config("planar2dof", ["training.iterations=3000", "training.checkpoint_every=1000"]))


def test_training_is_bit_for_bit_deterministic(run):
    again = train(load_config("planar2dof", ["training.iterations=3000", "training.checkpoint_every=1000"]))
    np.testing.assert_array_equal(run.model.weights.exc, again.model.weights.exc)
    np.testing.assert_array_equal(run.model.weights.inh, again.model.weights.inh)
    np.testing.assert_array_equal(run.spike_counts, again.spike_counts)


def test_weights_stay_in_bounds_and_budget(run):
    spec = run.model.spec
    for _, w in run.checkpoints:
        assert w.exc.min() >= 0 and w.exc.max() <= spec.synapses.c_e
        assert w.inh.min() >= spec.synapses.c_i and w.inh.max() <= 0
        assert np.all((w.exc - w.inh).sum(axis=0) <= spec.synapses.incoming_budget + 1e-9)
    assert [it for it, _ in run.checkpoints] == [1000, 2000, 3000]


def test_learned_map_servos_and_untrained_does_not(run):
    trained = servo_report(run.model, servo=SERVO).summary()
    assert trained["success_rate"] >= 0.8, trained
    untrained = train(load_config("planar2dof", ["training.iterations=1"])).model
    untrained.weights.exc[:] = 0.0
    untrained.weights.inh[:] = 0.0
    silent = servo_report(untrained, servo={**SERVO, "targets": 2}).summary()
    assert silent["success_rate"] == 0.0


def test_learned_weights_follow_the_inverse_jacobian(run):
    """Each xdot1 input neuron's strongest thetadot1 partner moves with the sign of E[thetadot1 | xdot1]."""
    model = run.model
    spec = model.spec
    w = model.weights.net
    rows = spec.slices["xdot1"]
    cols = slice(spec.slices["thetadot1"].start - spec.n_inputs, spec.slices["thetadot1"].stop - spec.n_inputs)
    pref = spec.bundle("thetadot1").codes[0].centers[np.argmax(w[rows, cols], axis=1)]
    xs = spec.bundle("xdot1").codes[0].centers
    slope_learned = np.polyfit(xs, pref, 1)[0]
    assert np.sign(slope_learned) == np.sign(model.linear_map[0, 0]) != 0


def test_training_monitor_records_the_first_iterations_and_changes_nothing():
    """The firing figure's raster is recorded during training; recording leaves the result bit for bit."""
    from dmsnn.engine import SpikeMonitor

    cfg = load_config("planar2dof", ["training.iterations=50", "training.checkpoint_every=50"])
    plain = train(cfg)
    run = train(cfg, monitor=SpikeMonitor(until_step=6 * 80))
    np.testing.assert_array_equal(run.model.weights.exc, plain.model.weights.exc)
    np.testing.assert_array_equal(run.spike_counts, plain.spike_counts)
    steps, neurons = run.raster.steps, run.raster.neurons
    assert steps.max() < 6 * 80 and np.all(np.diff(steps) >= 0)
    counts = np.bincount(neurons, minlength=run.model.spec.n_neurons)
    np.testing.assert_array_equal(counts, plain.spike_counts[:6].sum(axis=0))
