"""Engine benchmark: ms per 80 ms training iteration (exact STDP, after JIT) and per control period; the dense loop
(every neuron every step) beside the default one (settled inputs skipped, one thread) and the default one on every
thread of Numba's pool (``engine.numba.threads``) in the same run, and a conjunctive network with the defaults of
0.18.0 beside today's (:func:`previous_defaults`); with ``peers``, Brian2 and NEST on the same network in the same
run (:mod:`dmsnn.tools.peer_bench`)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..config import load_config
from ..control.activity import activity_summary
from ..control.controllers import DmsnnController
from ..control.online_learning import AdaptiveDmsnnController
from ..engine import Simulator, backend_class, make_simulator, simulator_for
from ..errors import ConfigError
from ..model.from_config import build_spec, differential_map_layout
from ..model.layouts import SeparateLayout
from ..model.network import NetworkSpec
from ..settings_tree import load_settings
from ..trained import TrainedModel
from .peer_bench import peer_ms

# joints, task dims, preset (None: the defaults), overrides; the separate sizes keep the defaults' synapse settings
SIZES: dict[str, tuple[int, int, str | None, tuple[str, ...]]] = {
    "2dof": (2, 2, None, ()),
    "4dof": (4, 3, None, ("network.neurons_per_bundle=136",)),
    "2dof-conjunctive": (2, 2, "planar2dof", ("network.layout=conjunctive",)),
    "4dof-conjunctive": (4, 3, "ur3-spatial", ("network.layout=conjunctive",)),
    "6dof-conjunctive": (6, 3, "ur5e-kinematic", ()),
    "7dof-conjunctive": (7, 3, "panda-kinematic", ()),
}
# ms per iteration: the activity-driven engine's goals (2-DOF separate and conjunctive, UR3-spatial conjunctive,
# the 7-joint preset); 4-DOF separate the 0.2 engine's; 6 joints: training 6000 iterations within 60 s
TARGET_MS = {
    "2dof": 0.05,
    "4dof": 0.5,
    "2dof-conjunctive": 0.1,
    "4dof-conjunctive": 0.5,
    "6dof-conjunctive": 10.0,
    "7dof-conjunctive": 1.0,
}
# a control period with online learning: 1 ms at the UR3-spatial conjunctive size (the activity-driven engine's
# goal), 5 ms elsewhere (the online-learning goal, set at the UR3-spatial separate size)
LEARNING_BUDGET_MS = {"4dof-conjunctive": 1.0}
DEFAULT_LEARNING_BUDGET_MS = 5.0
BENCH_CHUNKS = 8  # the timed loops take turns in this many chunks of their stimuli (_interleaved_train_ms)
BENCH_ROUNDS = 3  # control periods: the least of this many rounds, taking turns (_interleaved_control_ms)
PAPER_MS = 10.0  # paper Table compare: 80 ms of simulated time took 10 ms on NeMo


def previous_defaults(preset: str | None, overrides: tuple[str, ...]) -> tuple[str, ...]:
    """The conjunctive layout's defaults before 0.19.0, as overrides of ``preset``: no rest snap, and the output size
    the config gives the paper's layout (0.18 gave the conjunctive layout the network's). Conjunctive networks are
    also timed with them, beside today's defaults (docs/engine.md)."""
    net = load_config(preset, (*overrides, "network.layout=separate"))["network"]
    return ("network.drive.rest_snap_mv=false", f"network.neurons_per_bundle={SeparateLayout.output_size_of(net)}")


PEER_SIZES = ("2dof", "4dof")  # the sizes the peers run (the conjunctive ones are much slower on them)
PEER_ITERATIONS = {"2dof": 40, "4dof": 12}  # timed iterations per peer (each after 2 untimed ones)


def bench_network(
    n_joints: int,
    task_dim: int,
    preset: str | None = None,
    overrides: tuple[str, ...] = (),
    iterations: int = 2000,
    seed: int = 0,
    peer_iterations: int = 0,
) -> dict[str, Any]:
    """Time ``Simulator.train`` on random stimuli for a preset's network (its layout and size); returns figures.

    ``peer_iterations`` > 0 also times the peers (:func:`dmsnn.tools.peer_bench.peer_ms`) on the first of the same
    stimuli.
    """
    cfg = load_config(preset, overrides)
    ranges, spec, ext = network_and_stimuli(cfg, n_joints, task_dim, iterations, seed)
    steps = spec.timing.steps_per_iteration
    silent = ext.copy()  # every input silent (current 0; a new simulator's inputs start at rest and settle in their
    silent[:, : spec.n_inputs] = 0.0  # first step): the output layer, its teacher and the engine's fixed work
    # name -> (simulator, its stimuli, its config if its control periods are timed too)
    variants: dict[str, tuple[Simulator, np.ndarray, dict[str, Any] | None]] = {
        "dense": (make_simulator(spec, skip_settled=False), ext, None),
        "default": (make_simulator(spec), ext, cfg),
        "silent": (make_simulator(spec), silent, None),
    }
    if cfg["network"]["layout"] == "conjunctive":  # the defaults of 0.18.0, on the same samples (its own outputs)
        previous = previous_defaults(preset, overrides)
        cfg_old = load_config(preset, (*overrides, *previous))
        _, spec_old, ext_old = network_and_stimuli(cfg_old, n_joints, task_dim, iterations, seed)
        variants["previous"] = (make_simulator(spec_old), ext_old, cfg_old)
    threads = backend_class("numba").max_threads()
    if threads > 1:  # the default model on every thread of the pool
        cfg_par = load_config(preset, (*overrides, f"engine.numba.threads={threads}"))
        variants["threads"] = (simulator_for(cfg_par["engine"], spec), ext, cfg_par)
    train = dict(zip(variants, _interleaved_train_ms([(s, e) for s, e, _ in variants.values()], steps)))
    trained = {name: (c, s) for name, (s, _, c) in variants.items() if c is not None}
    control = dict(zip(trained, _interleaved_control_ms(list(trained.values()), ranges, n_joints, task_dim, seed + 1)))
    (dense_ms, _), (ms, counts), (floor_ms, _) = train["dense"], train["default"], train["silent"]
    (control_ms, learning_ms) = control["default"]
    activity = control_activity(cfg, ranges, variants["default"][0], n_joints, task_dim, seed + 1)
    extra: dict[str, Any] = {"threads": threads}
    if "previous" in train:
        extra["previous_defaults"] = list(previous)
        extra["previous_n_neurons"] = variants["previous"][0].spec.n_neurons
        extra["previous_ms_per_iteration"] = train["previous"][0]
        extra["previous_control_ms_per_period"], extra["previous_control_learning_ms_per_period"] = control["previous"]
    if "threads" in train:
        if not np.array_equal(train["threads"][1], counts):  # exact by design (docs/engine.md): a bug otherwise
            raise RuntimeError(f"the engine on {threads} threads gave other spikes than on one: please report it")
        extra["threads_ms_per_iteration"] = train["threads"][0]
        extra["threads_speedup"] = ms / train["threads"][0]
        extra["threads_control_ms_per_period"], extra["threads_control_learning_ms_per_period"] = control["threads"]
    period = cfg["control"]["period_ms"]
    peers = {} if peer_iterations <= 0 else {"peers": peer_ms(spec, ext[: peer_iterations + 2])}
    return {
        "layout": cfg["network"]["layout"],
        "n_neurons": spec.n_neurons,
        "n_synapse_pairs": spec.n_inputs * spec.n_outputs,
        "iterations": iterations,
        "ms_per_iteration": ms,
        "dense_ms_per_iteration": dense_ms,
        "speedup_vs_dense": dense_ms / ms,
        "output_layer_ms_per_iteration": floor_ms,
        "input_floor": spec.drive.input_floor,
        "inputs_with_current_per_iteration": float(np.count_nonzero(ext[:, : spec.n_inputs]) / iterations),
        "spiking_inputs_per_iteration": float(np.count_nonzero(counts[:, : spec.n_inputs]) / iterations),
        "spikes_per_iteration": float(counts.sum() / iterations),
        "realtime_factor": spec.timing.iteration_ms / ms,
        "control_period_ms": period,
        "control_ms_per_period": control_ms,
        "control_realtime_factor": period / control_ms,
        "control_learning_ms_per_period": learning_ms,
        "control_spikes_per_period": activity["spikes"],
        "control_synaptic_events_per_period": activity["synaptic_events"],
        **extra,
        **peers,
    }


def network_and_stimuli(
    cfg: dict[str, Any], n_joints: int, task_dim: int, iterations: int, seed: int = 0
) -> tuple[dict[str, list[float]], NetworkSpec, np.ndarray]:
    """The bench's network of a config on unit ranges, and its training currents for ``iterations`` random
    samples (``seed``): (ranges, spec, external currents (iterations, n_neurons))."""
    layout = differential_map_layout(cfg, n_joints, task_dim)
    names = layout.task.scalars + layout.task.velocity_names + layout.task.outputs
    ranges = {n: [-1.0, 1.0] for n in names}
    spec = build_spec(cfg, ranges, n_joints, task_dim)
    rng = np.random.default_rng(seed)
    values = layout.values(
        rng.uniform(-1, 1, (iterations, n_joints)),
        rng.uniform(-1, 1, (iterations, task_dim)),
        rng.uniform(-1, 1, (iterations, n_joints)),
    )
    return ranges, spec, np.concatenate([spec.input_currents(values), spec.teacher_currents(values)], axis=1)


def _interleaved_train_ms(
    runs: list[tuple[Simulator, np.ndarray]], steps: int, chunks: int = BENCH_CHUNKS
) -> list[tuple[float, np.ndarray]]:
    """Wall ms per training iteration of each (simulator, stimuli) after JIT, and its spike counts. The runs take
    turns, a chunk of their stimuli at a time, so that a drift of the machine's speed falls on all of them alike
    (one after the other, a drift of 30% within a minute showed as a false gap between the dense and the default
    loop); each simulator still trains on its whole sequence in order, so its results are those of one call."""
    for sim, _ in runs:
        sim.compile()
    elapsed = [0.0] * len(runs)
    counts: list[list[np.ndarray]] = [[] for _ in runs]
    for part in np.array_split(np.arange(len(runs[0][1])), chunks):
        if not len(part):
            continue
        for k, (sim, ext) in enumerate(runs):
            rows = ext[part[0] : part[-1] + 1]
            t0 = time.perf_counter()
            counts[k].append(sim.train(rows, steps))
            elapsed[k] += time.perf_counter() - t0
    return [(1e3 * t / len(ext), np.concatenate(c)) for t, (_, ext), c in zip(elapsed, runs, counts)]


def _interleaved_control_ms(
    trained: list[tuple[dict[str, Any], Simulator]],
    ranges: dict[str, list[float]],
    n_joints: int,
    task_dim: int,
    seed: int,
    rounds: int = BENCH_ROUNDS,
) -> list[tuple[float, float]]:
    """For each (config, trained simulator): the least over ``rounds`` rounds of :func:`control_period_ms` without
    and with online learning, on the same commands; in each round every one takes its turn, so that a drift of
    the machine's speed falls on all alike (one after the other, the learning period of one network read 7.4 ms
    in one minute and 4.9 ms two minutes later)."""
    best = [[np.inf, np.inf] for _ in trained]
    for _ in range(rounds):
        for k, (cfg, sim) in enumerate(trained):
            for j, learning in enumerate((False, True)):
                rng = np.random.default_rng(seed)
                ms = control_period_ms(cfg, ranges, sim, n_joints, task_dim, rng, learning=learning)
                best[k][j] = min(best[k][j], ms)
    return [(a, b) for a, b in best]


def bench_controller(
    cfg: dict[str, Any],
    ranges: dict[str, list[float]],
    sim: Simulator,
    n_joints: int,
    task_dim: int,
    learning: bool,
) -> DmsnnController:
    """The controller of ``sim``'s trained weights on the bench's unit ranges; ``learning``: the adapting one."""
    linear, transform = np.zeros((n_joints, task_dim)), np.eye(task_dim)
    model = TrainedModel(load_settings(cfg), ranges, sim.weights.copy(), 0.5, 0, linear, transform)
    return AdaptiveDmsnnController(model, filter_lambda=0.5) if learning else DmsnnController(model)


def control_period_ms(
    cfg: dict[str, Any],
    ranges: dict[str, list[float]],
    sim: Simulator,
    n_joints: int,
    task_dim: int,
    rng: np.random.Generator,
    periods: int = 200,
    learning: bool = False,
) -> float:
    """Wall ms of one control period with trained weights: ``DmsnnController.command`` (encode, run one period,
    decode); with ``learning``, :class:`AdaptiveDmsnnController`'s ``observe`` (pair, replay
    ``iterations_per_period`` STDP iterations, copy the changed weights) + ``command``, every period learned."""
    ctrl = bench_controller(cfg, ranges, sim, n_joints, task_dim, learning)
    q, commands = _random_run(ctrl, rng, periods)
    period_s = cfg["control"]["period_ms"] / 1e3
    x = np.zeros(task_dim)
    t0 = time.perf_counter()
    for k, v in enumerate(commands):
        if learning:
            ctrl.observe(q, x, k * period_s)
            x = x - v * period_s  # the sensor sees the opposite of the command: every period passes the gates
        ctrl.command(q, v)
    return 1e3 * (time.perf_counter() - t0) / periods


def _random_run(ctrl: DmsnnController, rng: np.random.Generator, periods: int) -> tuple[np.ndarray, np.ndarray]:
    """``ctrl`` reset at a random posture (returned) and ``periods`` random commands (rng)."""
    q = rng.uniform(-1, 1, ctrl.n_joints)
    ctrl.reset(q)
    return q, rng.uniform(-1, 1, (periods, ctrl.task_dim))


def control_activity(
    cfg: dict[str, Any],
    ranges: dict[str, list[float]],
    sim: Simulator,
    n_joints: int,
    task_dim: int,
    seed: int,
    periods: int = 200,
) -> dict[str, float]:
    """Spikes and synaptic events per control period (:mod:`dmsnn.control.activity`) on the commands that
    :func:`control_period_ms` times, untimed; the first period (after the warm-up) is left out."""
    ctrl = bench_controller(cfg, ranges, sim, n_joints, task_dim, learning=False)
    q, commands = _random_run(ctrl, np.random.default_rng(seed), periods)
    ctrl.command(q, commands[0])
    ctrl.activity.clear()
    for v in commands[1:]:
        ctrl.command(q, v)
    return activity_summary([ctrl.activity])["per_control_period"]


def run_bench(iterations: int = 2000, peers: bool = False, sizes: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Each of ``sizes`` (names of :data:`SIZES`, in that table's order; None: all), with its target and the paper's
    figure for comparison; ``peers``: Brian2 and NEST too, on the 2-DOF and 4-DOF sizes, with dmsnn's speed-up over
    each and over the fastest."""
    sizes = tuple(SIZES) if sizes is None else sizes
    unknown = [s for s in sizes if s not in SIZES]
    if unknown or not sizes:
        raise ConfigError(f"--sizes must name some of {', '.join(SIZES)}, got {', '.join(sizes) or 'none'}")
    out: dict[str, Any] = {}
    for name, (m, n, preset, overrides) in SIZES.items():
        if name not in sizes:
            continue
        k = PEER_ITERATIONS[name] if peers and name in PEER_SIZES else 0
        r = bench_network(m, n, preset, overrides, iterations, peer_iterations=k)
        r["target_ms"] = TARGET_MS[name]
        r["control_learning_budget_ms"] = LEARNING_BUDGET_MS.get(name, DEFAULT_LEARNING_BUDGET_MS)
        r["ratio_to_target"] = r["ms_per_iteration"] / TARGET_MS[name]
        r["speedup_vs_paper"] = PAPER_MS / r["ms_per_iteration"]
        timed = {p: ms for p, ms in r.get("peers", {}).items() if isinstance(ms, float)}
        if timed:
            r["speedup_vs_peers"] = {p: ms / r["ms_per_iteration"] for p, ms in timed.items()}
            r["best_peer"] = min(timed, key=timed.get)
            r["speedup_vs_best_peer"] = timed[r["best_peer"]] / r["ms_per_iteration"]
        out[name] = r
    return out


def bench_lines(results: dict[str, Any], peers: bool) -> list[str]:
    """The report ``dmsnn bench`` prints of :func:`run_bench`'s ``results``: per network its training and control
    times (ms), the dense loop's and the threads' beside them, and each peer's (``peers``)."""
    lines: list[str] = []
    for name, r in results.items():
        lines.append(
            f"{name} ({r['layout']} layout): {r['n_neurons']} neurons, {r['ms_per_iteration']:.4f} ms per 80 "
            f"ms iteration "
            f"(target {r['target_ms']} ms, ratio {r['ratio_to_target']:.2f}; {r['speedup_vs_paper']:.0f}x "
            f"the paper's 10 ms; "
            f"{r['realtime_factor']:.0f}x real time); control: {r['control_ms_per_period']:.3f} ms per "
            f"{r['control_period_ms']:g} ms period ({r['control_realtime_factor']:.0f}x real time); with online "
            f"learning {r['control_learning_ms_per_period']:.3f} ms per period (budget "
            f"{r['control_learning_budget_ms']:g} ms); {r['control_spikes_per_period']:.0f} spikes and "
            f"{r['control_synaptic_events_per_period']:.0f} synaptic events per period"
        )
        lines.append(
            f"  dense loop {r['dense_ms_per_iteration']:.4f} ms ({r['speedup_vs_dense']:.1f}x); input floor "
            f"{r['input_floor']:g}: {r['inputs_with_current_per_iteration']:.0f} inputs with current, "
            f"{r['spiking_inputs_per_iteration']:.0f} spiking, {r['spikes_per_iteration']:.0f} spikes per iteration; "
            f"with every input silent {r['output_layer_ms_per_iteration']:.4f} ms (the outputs and fixed work)"
        )
        if "threads_ms_per_iteration" in r:
            lines.append(
                f"  on {r['threads']} threads (engine.numba.threads, exact): {r['threads_ms_per_iteration']:.4f} ms "
                f"per iteration ({r['threads_speedup']:.2f}x one thread); control "
                f"{r['threads_control_ms_per_period']:.3f} ms, with online learning "
                f"{r['threads_control_learning_ms_per_period']:.3f} ms per period"
            )
        if "previous_defaults" in r:
            lines.append(
                f"  with the defaults of 0.18.0 (no rest snap, the network's output size: {r['previous_n_neurons']} "
                f"neurons; docs/engine.md): {r['previous_ms_per_iteration']:.4f} ms per iteration (today's "
                f"{r['ms_per_iteration'] / r['previous_ms_per_iteration']:.2f}x); control "
                f"{r['previous_control_ms_per_period']:.3f} ms, with online learning "
                f"{r['previous_control_learning_ms_per_period']:.3f} ms per period"
            )
        for peer, ms in r.get("peers", {}).items():
            figure = f"{ms:.3f} ms, dmsnn {ms / r['ms_per_iteration']:.0f}x faster" if isinstance(ms, float) else ms
            lines.append(f"  {peer}: {figure}")
        if "best_peer" in r:
            lines.append(f"  fastest peer: {r['best_peer']}, dmsnn {r['speedup_vs_best_peer']:.0f}x faster")
    if peers:
        lines.append(
            "  (NEST runs an approximation of the network: its izhikevich neuron and stdp_nn_symm_synapse; "
            "Brian2 runs the same network as dmsnn: dmsnn crosscheck)"
        )
    return lines
