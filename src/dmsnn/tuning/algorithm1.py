"""Algorithm 1 of the paper, automated: analyse the output neuron, compute C_E and S, train, measure ξ, adjust b.

Each step (a) analyses the output neuron (a, b, c, d): I*, the equilibria at its control
bias current, their eigenvalues and kind, the simulated rheobase; (b) computes C_E from I*
and S for the given Itr* with :mod:`dmsnn.tuning.rules`; (c) trains Itr* iterations and
measures ξ with the servo protocol on *held-out* targets (servo seed + 1000, so the
reported evaluation on the config's own seed stays unseen); (d) stops when ξ < e_th, else
increments b of the output neurons (the paper: "b is then incremented slightly until a
satisfactory performance is obtained"). The step with the lowest ξ is returned.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping
from contextlib import closing
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import validate
from ..executor import Executor, using
from ..robots import make_robot
from ..settings_tree import load_settings
from ..trained import TrainedModel
from ..training.trainer import make_samples, prepare, train
from ..worlds import servo_report
from .phase_plane import izhikevich_neuron
from .responses import describe
from .rules import excitatory_bound, learning_rate

HELD_OUT_SEED_OFFSET = 1000


@dataclass(frozen=True)
class TuneSettings:
    """Search settings: start and step of the output neurons' b, stop threshold e_th on ξ, budget of steps."""

    b_start: float = -0.1  # the paper's integrator suggestion (a, b, c, d) = (0.02, -0.1, -55, 6)
    b_step: float = 0.05
    max_steps: int = 8
    e_th: float = 0.5
    target_rate_hz: float = 15.0
    rho: float = 0.5
    servo_targets: int = 10
    servo_repeats: int = 1


@dataclass
class TuneResult:
    config: dict[str, Any]
    log: list[dict[str, Any]] = field(default_factory=list)
    best_step: int = 0
    wall_s: float = 0.0
    model: Any = None  # the trained model of the best step


def step_config(cfg: Mapping[str, Any], b: float, settings: TuneSettings) -> tuple[dict[str, Any], dict[str, Any]]:
    """The config for output-neuron ``b`` with C_E and S from the rules, and the analysis that produced them."""
    new = copy.deepcopy(dict(cfg))
    new["network"]["output_neuron"] = {**new["network"]["output_neuron"], "b": float(b)}
    new = validate(new)
    start = load_settings(new)
    robot = make_robot(start.robot)
    itr = start.training.iterations
    samples = make_samples(start, robot, itr, np.random.default_rng(start.training.seed))
    prepared = prepare(start, robot.joint_ranges_rad, samples)
    spec = prepared.spec
    out = izhikevich_neuron(new["network"]["output_neuron"], "network.output_neuron")
    analysis = describe(out, new["network"]["drive"]["output_bias"] * out.bifurcation_current)
    ce = excitatory_bound(spec, settings.target_rate_hz, settings.rho, prepared.values)
    c_e = float(np.clip(ce["c_e"], 0.5, 50.0))
    lr = learning_rate(spec, prepared.values, itr, c_e)
    new["network"]["synapses"].update(c_e=c_e, c_i=-c_e)
    new["network"]["stdp"]["s"] = lr.s
    return validate(new), {"analysis": analysis, "c_e_rule": ce, "s": lr.s, "g_per_iteration": lr.g_per_iteration}


StepTask = tuple[int, Mapping[str, Any], float, TuneSettings, Mapping[str, Any]]
"""(step k, config, output-neuron b, settings, held-out servo protocol)"""


def run_step(task: StepTask) -> tuple[dict[str, Any], dict[str, Any], TrainedModel]:
    """Step ``k`` of Algorithm 1 at output-neuron ``b``: its config, its log entry and its trained model (a task).

    Steps depend only on their ``b``, so they can run in any order and in parallel.
    """
    k, cfg, b, settings, held_out = task
    step_cfg, info = step_config(cfg, b, settings)
    model = train(load_settings(step_cfg)).model
    s = servo_report(model, servo=held_out).summary()
    entry = {
        "step": k,
        "b": b,
        "I_star": info["analysis"]["I_star"],
        "hopf_current": info["analysis"]["hopf_current"],
        "rheobase_simulated": info["analysis"]["rheobase_simulated"],
        "classification_at_bias": info["analysis"]["classification"],
        "c_e": step_cfg["network"]["synapses"]["c_e"],
        "s": info["s"],
        "xi": s["xi"],
        "success_rate": s["success_rate"],
        "e_mean_mm": s["e_mean_mm"],
        "direction_error_deg": s["direction_error_deg"],
    }
    return step_cfg, entry, model


def tune(
    cfg: Mapping[str, Any],
    settings: TuneSettings = TuneSettings(),
    progress: bool = True,
    executor: Executor | None = None,
) -> TuneResult:
    """Run Algorithm 1 from ``settings.b_start``; returns the best config and the log of every step.

    The steps are tasks of ``executor`` (default: one embedded worker), as many in flight as it
    has workers: the next steps train while one is judged, and those past the stopping step are
    cancelled, so the log is the sequential algorithm's.
    """
    izhikevich_neuron(cfg["network"]["output_neuron"], "network.output_neuron")  # Algorithm 1 steps its b
    t0 = time.perf_counter()
    held_out = {
        "seed": cfg["servo"]["seed"] + HELD_OUT_SEED_OFFSET,
        "targets": settings.servo_targets,
        "repeats": settings.servo_repeats,
    }
    result = TuneResult(config=dict(cfg))
    best_xi = np.inf
    tasks = (
        (k, dict(cfg), round(settings.b_start + k * settings.b_step, 10), settings, held_out)
        for k in range(settings.max_steps)
    )
    with using(executor) as ex, closing(ex.map(run_step, tasks, window=ex.n_workers)) as steps:
        for step_cfg, entry, model in steps:
            result.log.append(entry)
            k, xi = entry["step"], entry["xi"]
            if progress:
                print(
                    f"  step {k}: b={entry['b']:+.2f} I*={entry['I_star']:.2f} C_E={entry['c_e']:.2f} "
                    f"S={entry['s']:.4f} -> xi={xi:.3f}, success {entry['success_rate']:.0%}, "
                    f"e_mean {entry['e_mean_mm']:.1f} mm"
                )
            if np.isfinite(xi) and xi < best_xi:
                best_xi, result.best_step, result.config, result.model = xi, k, step_cfg, model
            if xi < settings.e_th:
                break
    result.wall_s = time.perf_counter() - t0
    return result
