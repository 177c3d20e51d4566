"""Learning stability across seeds, arms and layouts: servo metrics at 3000 and 6000 iterations.

    python benchmarks/stability.py planar2dof planar3link planar2dof-long [--set key=value ...] [--baselines]

For each preset and training seed 0, 1, 2: train 6000 iterations, evaluate the checkpoints
at 3000 and 6000 with the preset's servo protocol (15 targets x 5 repeats, servo seed 100)
and print success, e_mean (Algorithm 2), direction error and xi. ``--baselines`` adds the
pinv(J) and least-squares linear-map rows of each preset (trained on seed 0's data).
``--set network.layout=conjunctive`` compares layouts. About a minute per preset.
"""

from __future__ import annotations

import argparse

from dmsnn.config import load_config
from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.worlds import servo_report


def row(preset: str, name: str, neurons: object, seed: object, iteration: object, s: dict) -> str:
    return (
        f"| {preset} | {name} | {neurons} | {seed} | {iteration} | {s['success_rate']:.0%} | {s['e_mean_mm']:.1f} | "
        f"{s['direction_error_deg']:.1f} | {s['xi']:.2f} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument(
        "--iterations",
        type=int,
        nargs=2,
        default=[3000, 6000],
        metavar=("FIRST", "LAST"),
        help="evaluate at these iteration counts (LAST must be a multiple of FIRST)",
    )
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--baselines", action="store_true", help="also the pinv(J) and linear-map rows")
    args = ap.parse_args()
    first, last = args.iterations
    print("| preset | controller | neurons | seed | iterations | success | e_mean (mm) | direction error (deg) | xi |")
    print("|---|---|---|---|---|---|---|---|---|")
    for preset in args.presets:
        for seed in args.seeds:
            cfg = load_config(
                preset,
                [
                    f"training.seed={seed}",
                    f"training.iterations={last}",
                    f"training.checkpoint_every={first}",
                    *args.overrides,
                ],
            )

            def report(iteration: int, model, preset=preset, seed=seed) -> None:
                name = f"DMSNN {model.layout.name}"
                print(
                    row(preset, name, model.spec.n_neurons, seed, iteration, servo_report(model).summary()), flush=True
                )

            model = train(load_settings(cfg), on_checkpoint=report).model
            if args.baselines and seed == args.seeds[0]:
                for kind in ("pinv", "linear"):
                    print(row(preset, kind, "–", "–", "–", servo_report(model, kind).summary()), flush=True)


if __name__ == "__main__":
    main()
