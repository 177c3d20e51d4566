"""The paper's layout on the paper's arm at its joint limits: held vs. free joints, with and without the re-solve.

Trains planar2dof (3000 iterations) on each training seed and runs the servo protocol (15 targets x 5 repeats) on
each servo seed with every [servo] variant below; prints one row per (variant, training seed, servo seed) and
the success over all of them. Usage: ``python benchmarks/limit_escape.py --train-seeds 0,1,2 --servo-seeds 300,400``.
"""

from __future__ import annotations

import argparse

from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.worlds import servo_report

VARIANTS = {
    "held": {"joint_ranges": "held", "limit_escape": "none"},
    "held + resolve": {"joint_ranges": "held", "limit_escape": "resolve"},
    "free (paper)": {"joint_ranges": "free", "limit_escape": "none"},
    "held + integral": {"joint_ranges": "held", "limit_escape": "none", "integral_gain_per_s": 2.0},
    "held + pull": {"joint_ranges": "held", "limit_escape": "none", "path_gain_per_s": 10.0},
}


def seeds(text: str) -> list[int]:
    """A comma-separated list of seeds."""
    return [int(s) for s in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train-seeds", type=seeds, default=[0, 1, 2])
    ap.add_argument("--servo-seeds", type=seeds, default=[300, 400])
    ap.add_argument("--variants", default=",".join(list(VARIANTS)[:3]), help="comma-separated names of VARIANTS")
    ap.add_argument("--controller", default="dmsnn", help="dmsnn, pinv or linear")
    args = ap.parse_args()
    names = args.variants.split(",")
    print(f"{'variant':<16} {'train':>5} {'servo':>5} {'success':>8} {'e_mean mm':>10} {'dir err':>8} {'clipped':>8}")
    totals = {n: [0, 0] for n in names}
    for train_seed in args.train_seeds:
        model = train(load_settings("planar2dof", [f"training.seed={train_seed}"])).model
        for servo_seed in args.servo_seeds:
            for name in names:
                s = servo_report(model, args.controller, {**VARIANTS[name], "seed": servo_seed}).summary()
                totals[name][0] += s["n_success"]
                totals[name][1] += s["n_trials"]
                print(
                    f"{name:<16} {train_seed:>5} {servo_seed:>5} {s['success_rate']:>8.0%} {s['e_mean_mm']:>10.2f}"
                    f" {s['direction_error_deg']:>8.1f} {s['clipped_trial_fraction']:>8.2f}",
                    flush=True,
                )
    for name, (ok, n) in totals.items():
        print(f"{name}: {ok}/{n} = {ok / n:.1%} ({args.controller})")


if __name__ == "__main__":
    main()
