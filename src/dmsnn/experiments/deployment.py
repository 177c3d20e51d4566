"""``dmsnn deploycheck MAP.nir``: an exported map run by an independent simulator (Spyx) in dmsnn's servo loop,
beside dmsnn's own run of the same file (docs/export.md).

Both runs read the one NIR file: dmsnn through :func:`~dmsnn.export.read_nir_model` (its own LIF engine, with the
sidecar's refractory period), Spyx through :class:`~dmsnn.export.spyx_runner.SpyxRunner`. Both servo the model's
arm to the same targets with the same encoder, decoder and loop, so a difference comes from the simulators alone.
Reported: each run's servo summary (success, e_mean, activity) and, for the same inputs (each target's first
command, from rest, for the warm-up and one control period), the spike counts of every bundle in both. A third run,
dmsnn's engine with the refractory period set to 0 (NIR's LIF has none), splits the gap into what NIR cannot carry
and what Spyx's stepping adds.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from ..control.controllers import DmsnnController
from ..control.gain_schedule import approach_velocity
from ..control.servo import ServoSettings, trial_pairs
from ..export import read_nir_graph, read_nir_model
from ..export.nir_export import approximations
from ..export.nir_import import parse_map
from ..export.spyx_runner import SpyxRunner, reset_differences
from ..trained import TrainedModel
from ..worlds import run_protocol

SPYX = "spyx"
NO_REFRACTORY = "dmsnn-t_ref-0"


def without_refractory(model: TrainedModel) -> TrainedModel:
    """``model`` with t_ref = 0 in both layers: dmsnn's engine on the LIF neuron NIR describes."""
    s = model.settings
    layers = {f"network.{key}": {**s.get(f"network.{key}"), "t_ref": 0.0} for key in ("input_neuron", "output_neuron")}
    return dataclasses.replace(model, settings=s.replace(*(part for pair in layers.items() for part in pair)))


def spyx_controller(model: TrainedModel, runner: SpyxRunner) -> DmsnnController:
    """The model's controller (encoder, decoder, loop) with Spyx running the network."""
    controller = DmsnnController(model, runner=runner)
    controller.name = SPYX
    return controller


def bundle_counts(model: TrainedModel, runner: Any, tasks: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, int]:
    """Spikes of every bundle, summed over ``tasks``: for each, from rest, the warm-up and one control period under
    the task's first command (start posture, the loop's velocity toward the target)."""
    controller = DmsnnController(model, runner=runner)
    spec, robot = model.spec, model.robot
    settings = ServoSettings.from_config(model.settings.to_dict())
    steps = controller.warmup_steps + controller.period_steps
    totals = np.zeros(spec.n_neurons, dtype=np.int64)
    for q, target in tasks:
        v_d = approach_velocity(target - robot.fk(q), settings.max_speed_m_s, settings.gain_per_s)
        x_in, _ = controller.presentation.command(v_d)
        runner.reset()
        totals += runner.run(controller.external_currents(q, x_in), steps).counts(spec.n_neurons)
    return {b.name: int(totals[spec.slices[b.name]].sum()) for b in spec.bundles}


def deployment_check(
    nir_path: str | Path,
    sidecar: str | Path | None = None,
    targets: int | None = None,
    repeats: int = 1,
    seed: int | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """dmsnn's own LIF run and Spyx's run of the NIR file ``nir_path`` on the same targets (default: the model's
    servo protocol; ``repeats`` 1, as the network is reset for every trial and a repeat is a copy), and the spike
    counts of both on the same inputs."""
    path = Path(nir_path)
    model = read_nir_model(path, sidecar)
    parts = parse_map(path, read_nir_graph(path))
    spec = model.spec
    runner = SpyxRunner(parts, spec.timing.dt_ms)
    servo = model.settings.servo
    n_targets = servo.targets if targets is None else targets
    seed = servo.seed if seed is None else seed
    settings = ServoSettings.from_config(model.settings.to_dict())
    plain = without_refractory(model)
    no_ref = DmsnnController(plain)
    no_ref.name = NO_REFRACTORY
    controllers = {"dmsnn": DmsnnController(model), NO_REFRACTORY: no_ref, SPYX: spyx_controller(model, runner)}
    reports = {
        name: run_protocol(model.robot, controller, settings, n_targets, repeats, seed, progress).summary()
        for name, controller in controllers.items()
    }
    tasks = trial_pairs(model.robot, n_targets, seed)
    counts = {
        "dmsnn": bundle_counts(model, DmsnnController(model).sim, tasks),
        NO_REFRACTORY: bundle_counts(plain, DmsnnController(plain).sim, tasks),
        SPYX: bundle_counts(model, runner, tasks),
    }
    return {
        "nir_file": str(path),
        "layout": model.layout.name,
        "n_neurons": spec.n_neurons,
        "targets": n_targets,
        "repeats": repeats,
        "seed": seed,
        "servo": reports,
        "bundle_spikes_same_input": {
            b.name: {
                **{name: c[b.name] for name, c in counts.items()},
                "relative_difference": _relative(counts[SPYX][b.name], counts["dmsnn"][b.name]),
            }
            for b in spec.bundles
        },
        "gaps": {  # Spyx's run against dmsnn's own (the refractory period kept)
            "success_rate": reports[SPYX]["success_rate"] - reports["dmsnn"]["success_rate"],
            "e_mean_relative": _relative(reports[SPYX]["e_mean_mm"], reports["dmsnn"]["e_mean_mm"]),
        },
        "approximations": approximations(spec) + reset_differences(parts),
    }


def _relative(value: float, reference: float) -> float:
    return float("nan") if not reference or not np.isfinite(reference) else (value - reference) / reference


def summary_lines(result: dict[str, Any]) -> list[str]:
    """The check as the command prints it: the two servo rows, then the spikes per bundle."""
    lines = [f"{'simulator':<14} {'success':>8} {'e_mean mm':>10} {'spikes/period':>14} {'syn events/period':>18}"]
    for name, s in result["servo"].items():
        act = s["activity"]["per_control_period"]
        lines.append(
            f"{name:<14} {s['success_rate']:>8.0%} {s['e_mean_mm']:>10.2f} {act['spikes']:>14.1f}"
            f" {act['synaptic_events']:>18.0f}"
        )
    lines.append(f"{'bundle':<12} {'dmsnn':>8} {'t_ref 0':>8} {SPYX:>8} {'spyx/dmsnn':>11}   (spikes, same input)")
    for name, c in result["bundle_spikes_same_input"].items():
        lines.append(
            f"{name:<12} {c['dmsnn']:>8} {c[NO_REFRACTORY]:>8} {c[SPYX]:>8} {c['relative_difference']:>+11.1%}"
        )
    return lines
