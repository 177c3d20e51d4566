"""The rest snap (``network.drive.rest_snap_mv``): an input with no current near rest is set to rest.

It changes the model on purpose (docs/engine.md), so it must be applied identically everywhere: by the settled
path and the dense loop of the Numba backend, and by the Brian2 backend, bit for bit. Off (the default), nothing
changes.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_settled_inputs import spec_and_currents

from dmsnn.config import load_config
from dmsnn.engine import make_simulator
from dmsnn.engine.base import resting_state
from dmsnn.errors import ConfigError
from dmsnn.model.from_config import build_spec

SNAP = ["network.layout=conjunctive", "network.conjunctive.max_input_neurons=400", "network.drive.rest_snap_mv=0.001"]


def assert_same(a, b) -> None:
    for x, y in ((a.state.v, b.state.v), (a.state.u, b.state.u), (a.weights.exc, b.weights.exc)):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a.weights.inh, b.weights.inh)


def test_the_settled_path_and_the_dense_loop_snap_alike():
    spec, ext = spec_and_currents("planar2dof", SNAP, 50)
    steps = spec.timing.steps_per_iteration
    dense, active = make_simulator(spec, skip_settled=False), make_simulator(spec)
    np.testing.assert_array_equal(active.train(ext[:40], steps), dense.train(ext[:40], steps))
    assert_same(active, dense)
    rasters = [sim.run_sequence(ext[40:], 20) for sim in (dense, active)]  # control-like: a new input each period
    np.testing.assert_array_equal(rasters[1].neurons, rasters[0].neurons)
    np.testing.assert_array_equal(rasters[1].steps, rasters[0].steps)
    assert_same(active, dense)


def test_the_snap_changes_the_network_and_brings_inputs_to_rest_sooner():
    plain_overrides = [*SNAP[:-1], "network.drive.rest_snap_mv=false"]  # off: the layout's "auto" is on
    (snapped, ext), (plain, _) = (spec_and_currents("planar2dof", o, 20) for o in (SNAP, plain_overrides))
    assert snapped.drive.rest_snap_mv == 0.001 and plain.drive.rest_snap_mv is None
    rest_v, rest_u = (r[: snapped.n_inputs] for r in resting_state(snapped))
    at_rest = []
    for spec in (snapped, plain):
        sim = make_simulator(spec)
        sim.train(ext, spec.timing.steps_per_iteration)
        silent = ext[0].copy()
        silent[: spec.n_inputs] = 0.0  # every input loses its current: each decays to rest from where it was
        sim.run(silent, 100)
        v, u = sim.state.v[: spec.n_inputs], sim.state.u[: spec.n_inputs]
        at_rest.append(np.mean((v == rest_v) & (u == rest_u)))
    assert at_rest[0] == 1.0  # 100 ms after their current went: every input is at rest, bit for bit
    # without the snap, about half (measured) are still on their way or stopped a few bits off (a state the
    # discrete map keeps too): the snap changes the model, by a hair
    assert at_rest[1] < 0.9
    trained = [make_simulator(s) for s in (snapped, plain)]
    counts = [sim.train(ext, snapped.timing.steps_per_iteration) for sim in trained]
    assert not np.array_equal(trained[0].weights.exc, trained[1].weights.exc) or not np.array_equal(*counts)


@pytest.mark.brian2
def test_brian2_snaps_as_the_kernel_does():
    spec, ext = spec_and_currents("planar2dof", SNAP, 12)
    steps = spec.timing.steps_per_iteration
    numba, brian2 = make_simulator(spec), make_simulator(spec, backend="brian2")
    np.testing.assert_array_equal(brian2.train(ext[:8], steps), numba.train(ext[:8], steps))
    rasters = [sim.run_sequence(ext[8:], 20) for sim in (numba, brian2)]
    np.testing.assert_array_equal(rasters[1].neurons, rasters[0].neurons)
    np.testing.assert_array_equal(rasters[1].steps, rasters[0].steps)
    assert_same(brian2, numba)


@pytest.mark.parametrize("value", ["-0.1", "1.5", "'x'", "true"])
def test_a_snap_out_of_range_is_refused_with_its_key(value):
    with pytest.raises(ConfigError, match=r"network\.drive\.rest_snap_mv must be a number in \(0\.0, 1\.0\]"):
        load_config("planar2dof", [f"network.drive.rest_snap_mv={value}"])


def test_a_rest_too_near_zero_for_an_exact_snap_is_refused():
    """v + (rest - v) is rest exactly only if rest - v is (Sterbenz): a rest of 0.3 mV with a 1 mV snap is not."""
    lif = "{model='lif', tau_m=20.0, v_rest=-0.3, v_reset=-10.0, v_th=5.0, t_ref=1.0}"
    cfg = load_config("planar2dof", [f"network.input_neuron={lif}", "network.drive.rest_snap_mv=1.0"])
    names = ("theta1", "theta2", "xdot1", "xdot2", "thetadot1", "thetadot2")
    spec = build_spec(cfg, {k: [-1.0, 1.0] for k in names}, 2, 2)
    with pytest.raises(ValueError, match=r"network\.drive\.rest_snap_mv must be at most half"):
        make_simulator(spec)
