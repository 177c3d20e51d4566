"""The bench's timing loops: taking turns in chunks leaves each simulator's results those of one call."""

from __future__ import annotations

import numpy as np

from dmsnn.config import load_config
from dmsnn.engine import make_simulator
from dmsnn.model.from_config import build_spec, differential_map_layout
from dmsnn.tools.engine_bench import _interleaved_train_ms


def test_interleaved_chunks_give_the_spikes_and_weights_of_one_call() -> None:
    cfg = load_config("planar2dof", ["network.layout=conjunctive"])
    layout = differential_map_layout(cfg, 2, 2)
    names = layout.task.scalars + layout.task.velocity_names + layout.task.outputs
    spec = build_spec(cfg, {n: [-1.0, 1.0] for n in names}, 2, 2)
    rng = np.random.default_rng(0)
    values = layout.values(*(rng.uniform(-1, 1, (60, 2)) for _ in range(3)))
    ext = np.concatenate([spec.input_currents(values), spec.teacher_currents(values)], axis=1)
    steps = spec.timing.steps_per_iteration
    alone = make_simulator(spec)
    expected = alone.train(ext, steps)
    turns = [(make_simulator(spec), ext), (make_simulator(spec, skip_settled=False), ext)]
    results = _interleaved_train_ms(turns, steps, chunks=7)
    for (ms, counts), (sim, _) in zip(results, turns):
        assert ms > 0 and np.array_equal(counts, expected)
        assert np.array_equal(sim.weights.exc, alone.weights.exc) and np.array_equal(sim.weights.inh, alone.weights.inh)
    assert expected.sum() > 0
