"""``dmsnn bench --loop``: each shipped servo preset's control step on the wall clock's ticks, at the rates a camera
(30, 60 Hz) or a UR's RTDE (125, 500 Hz) runs, with and without online learning (docs/rate.md).

Per preset the network is the preset's own, its weights trained on :data:`TRAIN_ITERATIONS` random samples (the
engine bench's stimuli: spiking as in use, not a servo map); each step runs what the servo loop computes between
its sensing and its command: in the camera world the marker tracker on a rendered frame of the preset's scene,
then (learning) ``observe`` and ``command``. A step is timed by :class:`~dmsnn.control.rate.LoopClock` as in a
trial, for :data:`SECONDS_PER_RATE` seconds of ticks; the clock never stops it, so every miss is counted. The cable
presets step by settled moves, not on a clock, and ``summation`` servoes nothing: they are not timed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..config import load_config, preset_names
from ..control.controllers import DmsnnController
from ..control.rate import LoopClock, RateSettings, loop_summary
from ..control.visual_servo import VisualServoSettings
from ..engine import make_simulator
from ..errors import ConfigError
from ..robots import make_robot
from ..sensing import MarkerTracker
from ..worlds.camera import make_scene
from .engine_bench import bench_controller, network_and_stimuli

RATES_HZ = (30.0, 60.0, 125.0, 500.0)
SECONDS_PER_RATE = 2.0
TRAIN_ITERATIONS = 200
WARMUP_STEPS = 3  # untimed steps before the clock starts
WORLDS = ("kinematic", "camera")  # the worlds whose loop runs on a clock


def loop_presets() -> list[str]:
    """The shipped presets whose servo loop can run on a clock: those of the kinematic and the camera world, but
    ``summation`` (a layout-selection task, no arm)."""
    return [p for p in preset_names() if p != "summation" and load_config(p)["world"]["kind"] in WORLDS]


def _sensing(cfg: dict[str, Any]) -> Callable[[], None]:
    """What a step computes before the controller: in the camera world, tracking the marker in a frame the preset's
    scene rendered (rendered once; the camera renders, the loop tracks); nothing in the kinematic world."""
    if cfg["world"]["kind"] != "camera":
        return lambda: None
    scene = make_scene(cfg)
    try:
        frame = scene.capture()
    finally:
        scene.close()
    tracker = MarkerTracker.from_config(cfg["vision"])
    return lambda: tracker.detect(frame)


def bench_preset(name: str, rates: Sequence[float] = RATES_HZ, seconds: float = SECONDS_PER_RATE) -> dict[str, Any]:
    """``name``'s loop figures (:func:`~dmsnn.control.rate.loop_summary`) at each rate, without and with online
    learning: ``{"layout", "n_neurons", "runs": [{"rate_hz", "learning", ...figures}]}``."""
    cfg = load_config(name)
    robot = make_robot(cfg["robot"])
    dims = VisualServoSettings.from_config(cfg).dims if cfg["world"]["kind"] == "camera" else robot.task_dim
    ranges, spec, ext = network_and_stimuli(cfg, robot.n_joints, dims, TRAIN_ITERATIONS)
    sim = make_simulator(spec)
    sim.train(ext, spec.timing.steps_per_iteration)
    sense = _sensing(cfg)
    runs = []
    for learning in (False, True):
        ctrl = bench_controller(cfg, ranges, sim, robot.n_joints, dims, learning)
        runs += _timed_steps(ctrl, sense, robot.n_joints, dims, learning, rates, seconds)
    return {
        "layout": cfg["network"]["layout"],
        "n_neurons": spec.n_neurons,
        "world": cfg["world"]["kind"],
        "runs": runs,
    }


def _timed_steps(
    ctrl: DmsnnController,
    sense: Callable[[], None],
    n_joints: int,
    dims: int,
    learning: bool,
    rates: Sequence[float],
    seconds: float,
) -> list[dict[str, Any]]:
    """``ctrl``'s steps on the clock at each rate: sense, learn (the sensor sees the opposite of the command, so
    every step is learned), command; after :data:`WARMUP_STEPS` untimed ones (they compile what reset did not)."""
    rng = np.random.default_rng(0)
    q, x = rng.uniform(-1, 1, n_joints), np.zeros(dims)
    ctrl.reset(q)
    runs = []
    for n, rate in enumerate((RATES_HZ[0], *rates)):
        clock = LoopClock(RateSettings(rate, 1.0, 1))
        warmup = n == 0
        for k in range(WARMUP_STEPS if warmup else max(1, int(round(seconds * rate)))):
            clock.begin()
            sense()
            v = rng.uniform(-1, 1, dims)
            if learning:
                ctrl.observe(q, x, k / rate)  # type: ignore[attr-defined]
                x = x - v / rate
            ctrl.command(q, v)
            clock.ready()
            clock.sleep_to_tick()
        if not warmup:
            runs.append({"learning": learning, **loop_summary([clock.times], rate)})
    return runs


def run_loop_bench(presets: Sequence[str] | None = None, seconds: float = SECONDS_PER_RATE) -> dict[str, Any]:
    """:func:`bench_preset` of each of ``presets`` (None: :func:`loop_presets`)."""
    allowed = loop_presets()
    chosen = list(allowed if presets is None else presets)
    unknown = [p for p in chosen if p not in allowed]
    if unknown or not chosen:
        raise ConfigError(f"--presets must name some of {', '.join(allowed)}, got {', '.join(chosen) or 'none'}")
    return {name: bench_preset(name, seconds=seconds) for name in chosen}


def loop_lines(results: dict[str, Any]) -> list[str]:
    """The table ``dmsnn bench --loop`` prints: a row per preset, rate and learning."""
    lines = [
        f"{'preset':<18} {'layout':<12} {'learning':<8} {'rate Hz':>7} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} "
        f"{'missed':>7} {'fraction':>8} {'achieved Hz':>11}"
    ]
    for name, r in results.items():
        for run in r["runs"]:
            lines.append(
                f"{name:<18} {r['layout']:<12} {'yes' if run['learning'] else 'no':<8} {run['rate_hz']:>7g} "
                f"{run['compute_ms_p50']:>8.3f} {run['compute_ms_p99']:>8.3f} {run['compute_ms_max']:>8.3f} "
                f"{run['missed_deadlines']:>7d} {run['missed_fraction']:>8.1%} {run['achieved_rate_hz']:>11.1f}"
            )
    return lines
