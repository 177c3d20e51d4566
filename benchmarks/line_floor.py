"""A lower bound on Algorithm 2's per-trial deviation for any controller that holds the joints to their ranges.

    python benchmarks/line_floor.py panda-kinematic [ur5e-kinematic ...] [--iiwa] [--servo-seed 100]
        [--targets 15] [--points 200] [--restarts 8] [--check-pinv] [--set key=value ...]

A trial goes from fk(q_s) to x_d = fk(q_g); delta_max is the largest distance of its path from the segment
fk(q_s) -> x_d. Let R = fk(joint box), where every range-respecting path lies. For a segment point p strictly
between the ends, a continuous path from the start to within success_mm of x_d crosses the plane through p
perpendicular to the segment (p at most segment length - success_mm from the start); at the crossing point c, in
R, the nearest segment point is p, so delta_max >= |c - p| >= dist(p, R). Hence floor = max_p dist(p, R) bounds
every such controller's delta_max, and the mean floor over a controller's successful targets bounds its e_mean.

Caveats. The servo path is sampled once per period: as dist(., R) is 1-Lipschitz, the sampled delta_max is at
least floor - s, s the longest step between path points (about max_speed x period = 2 mm when the commanded speed
is followed). dist(p, R) is a box-bounded least-squares minimum found by local search (scipy's trf, lsmr steps, the
analytic Jacobian) from the previous point's solution, q_s, q_g and --restarts random postures (rng seed 0); a
missed global minimum would overstate it. The search stops at the first start that leaves p within 0.1 mm of R.
--check-pinv servos each target with pinv(J) and prints its delta_max and longest step beside the floor.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from custom_arm import HOME_DEG, IIWA14  # benchmarks/custom_arm.py, beside this script
from scipy.optimize import least_squares

from dmsnn.config import load_config
from dmsnn.control import PinvController, ServoSettings, servo_trial, trial_pairs
from dmsnn.robots import DHArm, Kinematics, make_robot

INSIDE_M = 1e-4  # a segment point within 0.1 mm of R counts as reachable


def dist_to_reach(robot: Kinematics, p: np.ndarray, starts: list[np.ndarray]) -> tuple[float, np.ndarray]:
    """Smallest |fk(theta) - p| over theta in the joint box found from ``starts``, and that theta."""
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    best, best_q = np.inf, starts[0]
    for q0 in starts:
        sol = least_squares(
            lambda th: robot.fk(th) - p,
            np.clip(q0, lo, hi),
            jac=robot.jacobian,
            bounds=(lo, hi),
            method="trf",
            tr_solver="lsmr",
        )
        d = float(np.linalg.norm(robot.fk(sol.x) - p))
        if d < best:
            best, best_q = d, sol.x
        if best <= INSIDE_M:
            break
    return best, best_q


def segment_floor(
    robot: Kinematics,
    q_s: np.ndarray,
    q_g: np.ndarray,
    n_points: int,
    restarts: int,
    success_m: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """dist(p, R) at ``n_points`` interior points of fk(q_s) -> fk(q_g) up to ``success_m`` before the goal."""
    x_s, x_g = robot.fk(q_s), robot.fk(q_g)
    length = float(np.linalg.norm(x_g - x_s))
    if length <= success_m:
        return np.zeros(n_points)
    dists, warm = [], q_s
    for t in np.linspace(0.0, 1.0 - success_m / length, n_points + 2)[1:-1]:
        randoms = list(robot.sample_joints(rng, restarts))
        d, warm = dist_to_reach(robot, x_s + t * (x_g - x_s), [warm, q_s, q_g, *randoms])
        dists.append(d)
    return np.array(dists)


def report(name: str, robot: Kinematics, cfg: dict, args: argparse.Namespace) -> None:
    """Print the per-target floors of ``robot`` under ``cfg``'s servo protocol and their summary."""
    s = cfg["servo"]
    n_targets = s["targets"] if args.targets is None else args.targets
    seed = s["seed"] if args.servo_seed is None else args.servo_seed
    settings = ServoSettings.from_config(cfg)
    # trial_pairs draws starts, then goals, from one rng: redraw them to keep q_g (it returns fk(q_g))
    rng = np.random.default_rng(seed)
    starts, goals = robot.sample_joints(rng, n_targets), robot.sample_joints(rng, n_targets)
    assert all(np.allclose(xd, robot.fk(g)) for (_, xd), g in zip(trial_pairs(robot, n_targets, seed), goals))
    print(f"== {name}: servo seed {seed}, {n_targets} targets, {args.points} points, {args.restarts} restarts")
    t0, search_rng = time.perf_counter(), np.random.default_rng(0)
    floors, pinv_dev, held, above = [], [], 0, 0
    for k, (q_s, q_g) in enumerate(zip(starts, goals)):
        d = segment_floor(robot, q_s, q_g, args.points, args.restarts, settings.success_m, search_rng)
        floors.append(d.max())
        line = f"target {k:2d}: floor {1e3 * d.max():7.3f} mm, mean {1e3 * d.mean():7.3f} mm, "
        line += f"outside R {np.mean(d > INSIDE_M):5.1%}"
        if args.check_pinv:
            tr = servo_trial(robot, PinvController(robot), q_s, robot.fk(q_g), settings, target_index=k)
            step = float(np.linalg.norm(np.diff(tr.path, axis=0), axis=1).max(initial=0.0))
            pinv_dev.append(tr.max_deviation_m if tr.success else np.nan)
            held += tr.touched_limit
            above += d.max() > tr.max_deviation_m
            line += f" | pinv delta_max {1e3 * tr.max_deviation_m:7.3f} mm, success {tr.success}, "
            line += f"held {tr.touched_limit}, longest step {1e3 * step:.2f} mm"
            line += "  FLOOR ABOVE PINV" if d.max() > tr.max_deviation_m else ""
        print(line, flush=True)
    f = 1e3 * np.array(floors)
    print(
        f"{name}: {np.sum(f > 1e3 * INSIDE_M)} of {n_targets} targets with floor > 0.1 mm; "
        f"e_mean floor {f.mean():.3f} mm, max {f.max():.3f} mm ({time.perf_counter() - t0:.1f} s)"
    )
    if args.check_pinv:
        print(
            f"{name}: pinv e_mean {1e3 * np.nanmean(pinv_dev):.3f} mm over {np.sum(~np.isnan(pinv_dev))} successes, "
            f"{held} held at a limit, {above} targets with floor > pinv delta_max"
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("presets", nargs="*")
    ap.add_argument("--iiwa", action="store_true", help="also the KUKA iiwa of benchmarks/custom_arm.py")
    ap.add_argument("--servo-seed", type=int, default=None, help="default: the config's servo.seed")
    ap.add_argument("--targets", type=int, default=None, help="default: the config's servo.targets")
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--restarts", type=int, default=8)
    ap.add_argument("--check-pinv", action="store_true")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    for preset in args.presets:
        cfg = load_config(preset, args.overrides)
        report(preset, make_robot(cfg["robot"]), cfg, args)
    if args.iiwa:
        arm = DHArm(IIWA14, np.stack([HOME_DEG - 30.0, HOME_DEG + 30.0], axis=1).tolist())
        report("iiwa (custom_arm.py)", arm, load_config(None, args.overrides), args)


if __name__ == "__main__":
    main()
