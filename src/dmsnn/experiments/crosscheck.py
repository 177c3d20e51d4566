"""``dmsnn crosscheck``: the same network, weights and inputs through the default backend and the Brian2 reference.

Three checks, each on the config's own network (its layout and size):

* **control**: the trained weights, fixed, under control-like input: a new (θ, ẋ) command
  from the training stream every control period, with the output bias, for ``seconds``.
  Reports ``spike_match_fraction`` (identical (step, neuron) pairs over their union),
  ``first_divergence_step`` and the first diverging spike.
* **training**: ``iterations`` more STDP iterations of the training stream (its first
  samples), from the trained weights, on both backends; ``weight_max_abs_diff`` over both
  weight matrices.
* **servo**: the servo protocol on ``targets`` targets with each backend's trained weights
  (both driven by the default engine, so that a difference can only come from the weights).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..engine import Raster, make_simulator
from ..errors import ConfigError
from ..robots import make_robot
from ..settings_tree import load_settings
from ..trained import TrainedModel
from ..training.trainer import make_samples, prepare, train_samples
from ..worlds import servo_report

REFERENCE = "brian2"
DEFAULT = "numba"


def compare_rasters(a: Raster, b: Raster) -> dict[str, Any]:
    """Agreement of two rasters: the fraction of (step, neuron) pairs they share, and where they first differ."""
    pa = set(zip(a.steps.tolist(), a.neurons.tolist()))
    pb = set(zip(b.steps.tolist(), b.neurons.tolist()))
    union = pa | pb
    only = sorted(pa ^ pb)
    first = None
    if only:
        step, neuron = only[0]
        first = {"step": step, "neuron": neuron, "only_in": DEFAULT if (step, neuron) in pa else REFERENCE}
    return {
        "spikes": {DEFAULT: len(pa), REFERENCE: len(pb)},
        "spike_match_fraction": len(pa & pb) / len(union) if union else 1.0,
        "first_divergence_step": None if first is None else first["step"],
        "first_diverging_spike": first,
    }


def crosscheck(
    cfg: Mapping[str, Any],
    seconds: float = 10.0,
    iterations: int = 200,
    targets: int = 3,
    target: str = "numpy",
    model: TrainedModel | None = None,
) -> dict[str, Any]:
    """Run the three checks on ``cfg``'s network; ``model``: fixed weights to use (default: trained as the config
    says on the default backend). ``target``: Brian2's code generation target."""
    t0 = time.perf_counter()
    settings = load_settings(cfg)
    robot = make_robot(settings.robot)
    tr = settings.training
    samples = make_samples(settings, robot, tr.iterations, np.random.default_rng(tr.seed))
    p = prepare(settings, robot.joint_ranges_rad, samples)
    spec = p.spec
    model = model if model is not None else train_samples(settings, robot.joint_ranges_rad, samples).model
    if (model.spec.n_inputs, model.spec.n_outputs) != (spec.n_inputs, spec.n_outputs):
        raise ConfigError(
            f"the model's network ({model.spec.n_inputs} inputs, {model.spec.n_outputs} outputs) is not the config's "
            f"({spec.n_inputs}, {spec.n_outputs}): leave out the --set keys that change the network"
        )
    values = p.values
    inputs = spec.input_currents(values)
    teach = spec.teacher_currents(values)
    period = max(1, int(round(settings.control.period_ms / spec.timing.dt_ms)))
    n_periods = max(1, int(round(seconds * 1e3 / (period * spec.timing.dt_ms))))
    order = np.random.default_rng(0).permutation(len(inputs))[:n_periods]
    control = np.concatenate([inputs[order], np.tile(spec.bias_currents(), (len(order), 1))], axis=1)
    learn_rows = np.concatenate([inputs[:iterations], teach[:iterations]], axis=1)

    result: dict[str, Any] = {
        "config": cfg.get("experiment", {}).get("name", "custom"),
        "layout": model.layout.name,
        "n_neurons": spec.n_neurons,
        "n_synapse_pairs": spec.n_inputs * spec.n_outputs,
        "brian2_target": target,
    }
    rasters, trained, wall = {}, {}, {}
    for backend in (DEFAULT, REFERENCE):
        options = {"target": target} if backend == REFERENCE else {}
        t1 = time.perf_counter()
        sim = make_simulator(model.spec, model.weights, backend=backend, **options)
        rasters[backend] = sim.run_sequence(control, period)
        learner = make_simulator(model.spec, model.weights, backend=backend, **options)
        learner.train(learn_rows, spec.timing.steps_per_iteration)
        trained[backend] = learner.weights.copy()
        wall[backend] = time.perf_counter() - t1
    result["control"] = {"seconds": n_periods * period * spec.timing.dt_ms / 1e3, **compare_rasters(*rasters.values())}
    a, b = trained.values()
    result["training"] = {
        "iterations": int(len(learn_rows)),
        "weight_max_abs_diff": float(max(np.abs(a.exc - b.exc).max(), np.abs(a.inh - b.inh).max())),
        "weight_max_abs": float(max(np.abs(a.exc).max(), np.abs(a.inh).max())),
    }
    servo = {"targets": targets, "repeats": 1}
    result["servo"] = {
        backend: {
            k: v
            for k, v in servo_report(dataclasses.replace(model, weights=w), servo=servo).summary().items()
            if k in ("success_rate", "e_mean_mm", "direction_error_deg", "final_error_mm", "n_targets")
        }
        for backend, w in trained.items()
    }
    result["wall_s"] = {**wall, "total": time.perf_counter() - t0}
    return result


def summary_lines(result: Mapping[str, Any]) -> list[str]:
    """The cross-check in a few lines for the terminal."""
    c, t = result["control"], result["training"]
    first = c["first_diverging_spike"]
    lines = [
        f"{result['config']} ({result['layout']}, {result['n_neurons']} neurons), "
        f"Brian2 target {result['brian2_target']}",
        f"  control {c['seconds']:g} s: spike_match_fraction {c['spike_match_fraction']:.6f} "
        f"({c['spikes'][DEFAULT]} vs {c['spikes'][REFERENCE]} spikes), first divergence: "
        + ("none" if first is None else f"step {first['step']}, neuron {first['neuron']} (only in {first['only_in']})"),
        f"  training {t['iterations']} iterations: weight_max_abs_diff {t['weight_max_abs_diff']:.3g} "
        f"(weights up to {t['weight_max_abs']:.3g})",
    ]
    for backend, s in result["servo"].items():
        lines.append(
            f"  servo with {backend}-trained weights: success {s['success_rate']:.0%}, e_mean {s['e_mean_mm']:.2f} mm"
        )
    return lines
