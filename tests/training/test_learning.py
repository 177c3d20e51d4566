"""End-to-end learning on a small real case with fixed seeds, and training invariants."""

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.worlds import servo_report

SERVO = {"targets": 5, "repeats": 1, "seed": 7}


CFG_3000 = ["training.iterations=3000", "training.checkpoint_every=1000"]


@pytest.fixture(scope="module")
def run():
    return train(load_settings("planar2dof", CFG_3000), record_spike_counts=True, keep_checkpoints=True)


def test_training_is_bit_for_bit_deterministic(run):
    again = train(load_settings("planar2dof", CFG_3000), record_spike_counts=True)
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
    untrained = train(load_settings("planar2dof", ["training.iterations=1"])).model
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
    plain = train(load_settings(cfg), record_spike_counts=True)
    run = train(load_settings(cfg), monitor=SpikeMonitor(until_step=6 * 80), record_spike_counts=True)
    np.testing.assert_array_equal(run.model.weights.exc, plain.model.weights.exc)
    np.testing.assert_array_equal(run.spike_counts, plain.spike_counts)
    steps, neurons = run.raster.steps, run.raster.neurons
    assert steps.max() < 6 * 80 and np.all(np.diff(steps) >= 0)
    counts = np.bincount(neurons, minlength=run.model.spec.n_neurons)
    np.testing.assert_array_equal(counts, plain.spike_counts[:6].sum(axis=0))


def test_streamed_currents_give_the_same_weights_however_the_stream_is_cut(monkeypatch):
    """The external currents are streamed in bounded batches; the engine carries its state across them."""
    from dmsnn.training import memory, trainer

    cfg = load_config("planar2dof", ["training.iterations=200", "training.checkpoint_every=50"])
    # 216 neurons: one batch per checkpoint
    whole = train(load_settings(cfg), record_spike_counts=True, keep_checkpoints=True)
    assert memory.stream_batch_iterations(216) >= 50
    monkeypatch.setattr(memory, "STREAM_BATCH_BYTES", 7 * 8 * 216)  # 7 iterations per batch, across checkpoints
    assert memory.stream_batch_iterations(216) == 7
    cut = train(load_settings(cfg), record_spike_counts=True, keep_checkpoints=True)
    np.testing.assert_array_equal(cut.model.weights.exc, whole.model.weights.exc)
    np.testing.assert_array_equal(cut.model.weights.inh, whole.model.weights.inh)
    np.testing.assert_array_equal(cut.spike_counts, whole.spike_counts)
    assert [it for it, _ in cut.checkpoints] == [it for it, _ in whole.checkpoints] == [50, 100, 150, 200]
    for (_, a), (_, b) in zip(cut.checkpoints, whole.checkpoints):
        np.testing.assert_array_equal(a.exc, b.exc)
    robot = whole.model.robot
    settings = load_settings(cfg)
    samples = trainer.make_samples(settings, robot, 200, np.random.default_rng(0))
    p = trainer.prepare(settings, robot.joint_ranges_rad, samples)
    one = trainer.learn(p.spec, p.values, [200], batch_iterations=1)
    np.testing.assert_array_equal(one.sim.weights.exc, whole.model.weights.exc)


def test_spike_counts_and_checkpoints_are_kept_only_when_asked():
    cfg = load_config("planar2dof", ["training.iterations=40", "training.checkpoint_every=20"])
    plain = train(load_settings(cfg))
    assert plain.spike_counts is None and plain.checkpoints is None
    seen = []
    kept = train(
        load_settings(cfg), on_checkpoint=lambda it, m: seen.append(it), record_spike_counts=True, keep_checkpoints=True
    )
    assert seen == [20, 40]
    assert kept.spike_counts.shape == (40, kept.model.spec.n_neurons) and kept.spike_counts.sum() > 0
    assert [it for it, _ in kept.checkpoints] == [20, 40]
    np.testing.assert_array_equal(kept.checkpoints[-1][1].exc, plain.model.weights.exc)
    np.testing.assert_array_equal(kept.model.weights.exc, plain.model.weights.exc)


def test_size_guard_counts_what_training_allocates_and_names_what_to_change():
    from dmsnn.errors import ConfigError
    from dmsnn.training import memory

    def est(*overrides, **kw):
        cfg = load_config("planar2dof", list(overrides))
        return memory.check_training_size(load_settings(cfg), 2, 2, **kw)

    small, long = est("training.iterations=3000"), est("training.iterations=30000")
    assert (small.n_inputs, small.n_outputs) == (144, 72) and small.base == memory.BASE_RSS_BYTES
    assert long.total / small.total < 1.1  # without spike counts and checkpoints: nearly independent of iterations
    assert long.batch_iterations == 300  # one checkpoint interval (a streamed batch is never longer)
    counted = est("training.iterations=30000", record_spike_counts=True, keep_checkpoints=True)
    assert counted.spike_counts == 8 * 30000 * 216 and counted.checkpoints == 2 * 8 * 144 * 72 * 100
    conj = est("network.layout=conjunctive")
    assert conj.n_inputs == 1900 and conj.batch_iterations == memory.stream_batch_iterations(1972) < 300
    assert conj.network >= 5 * 8 * 1900 * 72 and conj.currents == 3 * 8 * conj.batch_iterations * 1972
    with pytest.raises(
        ConfigError, match=r"would need .* GiB at peak \(limit 4 GiB\): network .* network\.neurons_per"
    ):
        est("network.neurons_per_bundle=4096")  # 16384 inputs x 8192 outputs
    with pytest.raises(ConfigError, match=r"samples .* GiB \(lower training\.iterations\)"):
        est("training.iterations=10000000")  # the config's largest: drawing the samples needs ~4 GB
    with pytest.raises(ConfigError, match=r"spike counts \d+\.\d GiB \(record_spike_counts=False\)"):
        est("training.iterations=3000000", record_spike_counts=True)
