"""The Numba engine's threads (``engine.numba.threads``): any count gives the same bits as the dense loop.

The settled path runs the input layer in chunks, the output layer in groups of whole bundles and the STDP
update in parts of its columns and inputs, each part on a thread (:mod:`dmsnn.engine.kernels`). Every neuron
and synapse sees the same operations in the same order whatever the parts, so training, control runs and
learning must agree bit for bit with one thread and with the dense loop, whatever the machine's cores (Numba
runs more parts than threads one after another).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_settled_inputs import spec_and_currents

from dmsnn.config import load_config
from dmsnn.engine import make_simulator, simulator_for
from dmsnn.engine.kernels import _bundle_groups, _even_parts
from dmsnn.errors import ConfigError

CASES = [
    ("planar2dof", []),  # no floor: nothing settles
    ("planar2dof", ["network.layout=conjunctive"]),
    ("planar2dof", ["network.layout=conjunctive", "network.drive.rest_snap_mv=0.01"]),
    ("planar2dof", ["network.layout=conjunctive", "network.drive.rest_snap_mv=false"]),
    ("planar2dof", ["network.synapses.outgoing_budget=6.0", "network.synapses.incoming_budget=8.0"]),
    ("planar2dof", ["network.stdp.pairing=all"]),
    ("planar2dof-lif", ["network.layout=conjunctive"]),
]


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.weights.exc, b.weights.exc)
    np.testing.assert_array_equal(a.weights.inh, b.weights.inh)
    np.testing.assert_array_equal(a.state.v, b.state.v)
    np.testing.assert_array_equal(a.state.u, b.state.u)


@pytest.mark.parametrize(("preset", "overrides"), CASES)
def test_any_thread_count_trains_and_controls_as_the_dense_loop(preset, overrides):
    spec, ext = spec_and_currents(preset, overrides, 50)
    steps = spec.timing.steps_per_iteration
    sims = [make_simulator(spec, skip_settled=False)] + [make_simulator(spec, threads=t) for t in (1, 2, 3)]
    counts = [sim.train(ext[:40], steps) for sim in sims]
    rasters = [sim.run_sequence(ext[40:], 20) for sim in sims]
    learned = [sim.run(ext[45], steps, learn=True) for sim in sims]
    assert counts[0][:, : spec.n_inputs].sum() > 100 and counts[0][:, spec.n_inputs :].sum() > 100
    assert sims[0].weights.exc.any()  # STDP did change weights, so the comparison covers it
    for sim, c, r, learn in zip(sims[1:], counts[1:], rasters[1:], learned[1:]):
        np.testing.assert_array_equal(c, counts[0])
        np.testing.assert_array_equal(r.steps, rasters[0].steps)
        np.testing.assert_array_equal(r.neurons, rasters[0].neurons)
        np.testing.assert_array_equal(learn.neurons, learned[0].neurons)
        _same(sim, sims[0])


def test_output_groups_hold_whole_bundles():
    spec, _ = spec_and_currents("planar2dof", [], 1)
    net = make_simulator(spec)._topology
    n_out = spec.n_neurons - spec.n_inputs
    starts = {int(s) for s in np.unique(net.out_lo)}
    for parts in (1, 2, 3, 8):
        bounds = _bundle_groups(net.out_lo, n_out, parts)
        assert bounds[0] == 0 and bounds[-1] == n_out
        assert np.all(np.diff(bounds) > 0)
        assert len(bounds) - 1 == min(parts, len(starts))  # two bundles: never more than two groups
        assert set(bounds[:-1].tolist()) <= starts


@pytest.mark.parametrize(("n", "parts", "expected"), [(10, 3, [0, 3, 6, 10]), (2, 4, [0, 1, 2]), (0, 2, [0, 0])])
def test_even_parts(n, parts, expected):
    assert _even_parts(n, parts).tolist() == expected


def test_the_config_sets_the_threads():
    spec, _ = spec_and_currents("planar2dof", [], 1)
    cfg = load_config("planar2dof", ["engine.numba.threads=2"])
    assert simulator_for(cfg["engine"], spec)._threads == 2
    for bad in ("0", "1.5", "true", "300"):
        with pytest.raises(ConfigError, match=r"engine.numba.threads"):
            load_config("planar2dof", [f"engine.numba.threads={bad}"])
    for bad in (0, 1.5, True, 300):  # the simulator checks its arguments against the config's declarations
        with pytest.raises(ConfigError, match=r"engine.numba.threads must be an integer in \[1, 256\]"):
            make_simulator(spec, threads=bad)
    with pytest.raises(ConfigError, match="engine.numba.skip_settled must be true or false"):
        make_simulator(spec, skip_settled=1)
