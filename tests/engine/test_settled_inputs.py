"""The engine's settled-input path against its dense loop, and the input floor that lets inputs settle.

The default backend skips an input whose last step left its state bit-identical under the same current
(``engine.numba.skip_settled``, :func:`dmsnn.engine.kernels.run_steps`). That must be exact: the same spikes,
states and weights as the dense loop, bit for bit, whatever ran before (training, control sequences, a set
state). These tests compare the two on networks where most inputs do settle (so the skipping is exercised, and
checked to be).
"""

from __future__ import annotations

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.engine import make_simulator, simulator_for
from dmsnn.errors import ConfigError
from dmsnn.model.from_config import build_spec, differential_map_layout
from dmsnn.model.layouts.separate import InputEncoder


def spec_and_currents(preset: str, overrides: list[str], k: int, seed: int = 0):
    """A planar 2-DOF preset's network on unit ranges and the training currents of ``k`` random samples."""
    cfg = load_config(preset, overrides)
    m, n = 2, 2
    layout = differential_map_layout(cfg, m, n)
    names = layout.task.scalars + layout.task.velocity_names + layout.task.outputs
    ranges = {name: [-1.0, 1.0] for name in names}
    spec = build_spec(cfg, ranges, m, n)
    rng = np.random.default_rng(seed)
    values = layout.values(rng.uniform(-1, 1, (k, m)), rng.uniform(-1, 1, (k, n)), rng.uniform(-1, 1, (k, m)))
    return spec, np.concatenate([spec.input_currents(values), spec.teacher_currents(values)], axis=1)


CASES = [
    ("planar2dof", ["network.drive.input_floor=0.05"]),
    ("planar2dof", ["network.layout=conjunctive", "network.drive.input_floor=0.01"]),
]


@pytest.mark.parametrize(("preset", "overrides"), CASES)
def test_training_with_settled_inputs_skipped_equals_the_dense_loop(preset, overrides):
    spec, ext = spec_and_currents(preset, overrides, 60)
    steps = spec.timing.steps_per_iteration
    dense, active = make_simulator(spec, skip_settled=False), make_simulator(spec)
    counts_dense, counts_active = dense.train(ext, steps), active.train(ext, steps)
    np.testing.assert_array_equal(counts_active, counts_dense)
    np.testing.assert_array_equal(active.weights.exc, dense.weights.exc)
    np.testing.assert_array_equal(active.weights.inh, dense.weights.inh)
    np.testing.assert_array_equal(active.state.v, dense.state.v)
    np.testing.assert_array_equal(active.state.u, dense.state.u)
    assert counts_dense[:, : spec.n_inputs].any(axis=0).sum() > 10  # inputs did spike and learn
    # the floor let most inputs settle: skipping happened (else this test would not test it)
    assert np.isfinite(active._settled_at).mean() > 0.5


def test_control_runs_and_set_state_after_training_stay_bit_identical():
    spec, ext = spec_and_currents("planar2dof", CASES[1][1], 40)
    steps = spec.timing.steps_per_iteration
    sims = [make_simulator(spec, skip_settled=False), make_simulator(spec)]
    for sim in sims:
        sim.train(ext[:30], steps)
    rasters = [sim.run_sequence(ext[30:], 20) for sim in sims]
    np.testing.assert_array_equal(rasters[1].steps, rasters[0].steps)
    np.testing.assert_array_equal(rasters[1].neurons, rasters[0].neurons)
    # a state set from outside invalidates what the engine knew about settled inputs
    rng = np.random.default_rng(3)
    v = sims[0].state.v + rng.normal(0, 1e-9, spec.n_neurons)
    for sim in sims:
        sim.set_state(v, sims[0].state.u)
    rasters = [sim.run(ext[35], steps, learn=True) for sim in sims]
    np.testing.assert_array_equal(rasters[1].neurons, rasters[0].neurons)
    np.testing.assert_array_equal(sims[1].state.v, sims[0].state.v)
    np.testing.assert_array_equal(sims[1].weights.exc, sims[0].weights.exc)


def test_without_a_floor_the_settled_path_still_runs():
    """With no floor a Gaussian tail gives every input a new current each run, so nothing settles; the settled
    path runs all the same: its layer-by-layer loop is the faster one (docs/engine.md), and it is exact."""
    spec, _ = spec_and_currents("planar2dof", ["network.layout=conjunctive", "network.drive.input_floor=0"], 1)
    assert make_simulator(spec)._topology.skip_settled is True


def test_the_conjunctive_layout_owns_its_floor():
    spec, _ = spec_and_currents("planar2dof", ["network.layout=conjunctive"], 1)
    assert spec.drive.input_floor == 0.05
    spec, _ = spec_and_currents("planar2dof", [], 1)
    assert spec.drive.input_floor == 0.0  # the paper's layout keeps every current


def test_input_floor_zeroes_only_currents_below_it():
    spec0, ext0 = spec_and_currents("planar2dof", [], 50)
    spec1, ext1 = spec_and_currents("planar2dof", ["network.drive.input_floor=0.05"], 50)
    n_in = spec0.n_inputs
    peak = spec0.drive.input_current * spec0.inputs[0].neuron.bifurcation_current
    low = ext0[:, :n_in] < 0.05 * peak
    assert 0 < low.mean() < 1
    assert np.all(ext1[:, :n_in][low] == 0.0)
    np.testing.assert_array_equal(ext1[:, :n_in][~low], ext0[:, :n_in][~low])
    np.testing.assert_array_equal(ext1[:, n_in:], ext0[:, n_in:])  # teaching currents are not floored
    # the separate layout's control-time encoder applies the same floor
    enc = InputEncoder(spec1)
    rng = np.random.default_rng(0)
    theta, xdot = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
    layout = differential_map_layout(load_config("planar2dof", ["network.drive.input_floor=0.05"]), 2, 2)
    ref = spec1.input_currents(layout.input_values(theta[None], xdot[None]))[0]
    np.testing.assert_allclose(enc(theta, xdot), ref, rtol=1e-12, atol=0)
    assert np.count_nonzero(ref == 0.0) > 0


@pytest.mark.parametrize("value", [-0.01, 0.6, float("nan"), "0.1"])
def test_input_floor_out_of_range_is_refused(value):
    with pytest.raises(ConfigError, match="network.drive.input_floor"):
        load_config("planar2dof", [f"network.drive.input_floor={value!r}"])


def test_skip_settled_must_be_a_bool():
    spec, _ = spec_and_currents("planar2dof", [], 1)
    with pytest.raises(ValueError, match="skip_settled"):
        make_simulator(spec, skip_settled="yes")


def test_the_config_chooses_the_loop():
    spec, _ = spec_and_currents("planar2dof", CASES[0][1], 1)
    for value in (True, False):
        cfg = load_config("planar2dof", [f"engine.numba.skip_settled={str(value).lower()}"])
        assert simulator_for(cfg["engine"], spec)._topology.skip_settled is value
    with pytest.raises(ConfigError, match="engine.numba.skip_settled"):
        load_config("planar2dof", ["engine.numba.skip_settled=1"])


def test_settled_inputs_are_found_at_the_end_of_every_eighth_step_of_a_run():
    """The settled path looks for settled inputs only at the end of every ``SETTLE_CHECK_STEPS``-th step of a
    run: runs shorter than that never skip an input, longer ones do, and runs of any length stay exact."""
    from dmsnn.engine.kernels import SETTLE_CHECK_STEPS

    spec, ext = spec_and_currents("planar2dof", CASES[1][1], 30)
    for steps, settles in ((SETTLE_CHECK_STEPS - 1, False), (SETTLE_CHECK_STEPS + 5, True)):
        dense, active = make_simulator(spec, skip_settled=False), make_simulator(spec)
        rasters = [sim.run_sequence(ext, steps) for sim in (dense, active)]
        np.testing.assert_array_equal(rasters[1].steps, rasters[0].steps)
        np.testing.assert_array_equal(rasters[1].neurons, rasters[0].neurons)
        np.testing.assert_array_equal(active.state.v, dense.state.v)
        np.testing.assert_array_equal(active.state.u, dense.state.u)
        assert np.isfinite(active._settled_at).any() == settles
