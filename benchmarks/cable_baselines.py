"""Shape servoing of the cable world by its baselines: success rate, median steps and median final contour RMS.

    python benchmarks/cable_baselines.py [--seeds 100 200] [--targets 20] [--features fourier2 fourier1 points]
        [--controllers fd broyden linear] [--babble 300] [--sensor vision] [--timing]

``--timing`` first times one servo step part by part (``--timing --features`` with no feature set: only that).

For each feature set and target seed: ``--targets`` tasks (start and target poses uniform in the gripper box, the
target's shape recorded from the canonical reset), each controller servoing every task from its start. Success: the
sensed contour within 2 mm RMS of the target's within 150 steps of at most 3 mm / 3 deg. The linear map is fitted on
``--babble`` babbling moves (seed 0, never a target seed). Develop on seeds 1 2 3; report seeds 100 and 200.
"""

from __future__ import annotations

import argparse
import functools
import os
import shlex
import sys
import time
from collections import Counter

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from dmsnn.worlds.cable import (  # noqa: E402
    SHIPPED,
    BroydenController,
    CablePlant,
    FdJacobianController,
    FourierFeatures,
    LinearMapController,
    PointFeatures,
    TruthSensor,
    VisionSensor,
    babble,
    extract_centerline,
    fd_jacobian,
    make_tasks,
    plant_probe,
    shape_servo_trial,
)

FEATURES = {"fourier1": lambda: FourierFeatures(1), "fourier2": lambda: FourierFeatures(2), "points": PointFeatures}
SENSORS = {"vision": VisionSensor, "truth": TruthSensor}


def time_servo_step(plant: CablePlant, moves: int = 200, rounds: int = 3) -> None:
    """Print ms per servo step split into settle (a 3 mm / 3 deg move), render, centre line and features: each part's
    median over ``moves`` random moves, and the least of ``rounds`` rounds' medians (a shared machine)."""
    sensor = VisionSensor(plant, FourierFeatures(2))
    camera, spec = sensor.camera, plant.spec
    rng = np.random.default_rng(0)
    rounds_ms, sim_steps = [], []
    for _ in range(rounds):
        plant.reset()
        parts = []
        for _ in range(moves):
            t0 = time.perf_counter()
            report = plant.command(rng.uniform(-1.0, 1.0, 3) * [0.003, 0.003, np.radians(3.0)])
            t1 = time.perf_counter()
            image = camera.render()
            t2 = time.perf_counter()
            points = extract_centerline(image, camera.geometry, spec.radius_m, spec.length_m, 41)
            t3 = time.perf_counter()
            sensor.features(points)
            t4 = time.perf_counter()
            parts.append((t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0))
            sim_steps.append(report.steps)
            if report.snapped:
                plant.reset()
        rounds_ms.append(np.median(parts, axis=0) * 1e3)
    best = np.min(rounds_ms, axis=0)
    print(
        f"# ms per servo step (median of {moves} moves, least of {rounds} rounds): settle {best[0]:.2f} "
        f"({np.median(sim_steps):.0f} steps), render {best[1]:.2f}, centre line {best[2]:.2f}, features "
        f"{best[3]:.3f}; total {best[4]:.2f}"
    )


def run(args: argparse.Namespace) -> None:
    plant = CablePlant(SHIPPED)
    if args.timing:
        time_servo_step(plant)
    if not args.features:
        return
    header = f"{'features':<9} {'dim':>3} {'controller':<11} {'seeds':<9} {'success':>8} {'median steps':>12} "
    header += f"{'median final mm':>15} {'ms/step':>7}  stops"
    print(header)
    for feature_name in args.features:
        features = FEATURES[feature_name]()
        sensor = SENSORS[args.sensor](plant, features)
        data = babble(plant, sensor, args.babble, seed=0)
        print(f"# {feature_name}: babbling {args.babble} moves kept, {data.dropped} dropped (snap, no settle or lost)")
        controllers = {
            "fd": FdJacobianController(functools.partial(fd_jacobian, plant, sensor)),
            "broyden": BroydenController(plant_probe(plant, sensor), plant.lo, plant.hi),
            "linear": LinearMapController.fit(data),
        }
        tasks = {seed: make_tasks(plant, sensor, args.targets, seed) for seed in args.seeds}
        for name in args.controllers:
            pooled = []
            for seed in args.seeds:
                start = time.perf_counter()
                results = [
                    shape_servo_trial(plant, sensor, controllers[name], task.target_points, start=task.start)
                    for task in tasks[seed]
                ]
                wall = time.perf_counter() - start
                pooled += results
                _row(feature_name, features.dim, name, str(seed), results, wall)
            if len(args.seeds) > 1:
                _row(feature_name, features.dim, name, "all", pooled, None)
        sensor.close()
    print("reproduce:", shlex.join([os.path.basename(sys.executable), *sys.argv]))


def _row(feature_name: str, dim: int, name: str, seeds: str, results: list, wall: float | None) -> None:
    ok = [r for r in results if r.success]
    steps = f"{np.median([r.steps for r in ok]):.0f}" if ok else "-"
    final = np.median([r.final_rms_m for r in results]) * 1e3
    per_step = f"{wall / max(sum(r.steps for r in results), 1) * 1e3:.1f}" if wall is not None else ""
    stops = ", ".join(f"{k} {v}" for k, v in sorted(Counter(r.stop for r in results).items()))
    print(
        f"{feature_name:<9} {dim:>3} {name:<11} {seeds:<9} {100 * len(ok) / len(results):>7.0f}% {steps:>12} "
        f"{final:>15.2f} {per_step:>7}  {stops}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[100, 200])
    parser.add_argument("--targets", type=int, default=20)
    parser.add_argument("--features", nargs="*", choices=sorted(FEATURES), default=["fourier2", "fourier1", "points"])
    parser.add_argument(
        "--controllers", nargs="+", choices=["fd", "broyden", "linear"], default=["fd", "broyden", "linear"]
    )
    parser.add_argument("--babble", type=int, default=300)
    parser.add_argument("--sensor", choices=sorted(SENSORS), default="vision")
    parser.add_argument("--timing", action="store_true", help="first time one servo step, part by part")
    run(parser.parse_args())


if __name__ == "__main__":
    main()
