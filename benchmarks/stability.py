"""Learning stability across seeds and arms: servo metrics at 3000 and 6000 iterations.

    python benchmarks/stability.py planar2dof planar3link planar2dof-long [--set key=value ...]

For each preset and training seed 0, 1, 2: train 6000 iterations, evaluate the checkpoints
at 3000 and 6000 with the preset's servo protocol (15 targets x 5 repeats, servo seed 100)
and print success, e_mean (Algorithm 2), direction error and xi. Takes about a minute per preset.
"""

from __future__ import annotations

import argparse

from dmsnn.config import load_config
from dmsnn.experiments.evaluate import servo_report
from dmsnn.training import train


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    print("| preset | seed | iterations | success | e_mean (mm) | direction error (deg) | xi |")
    print("|---|---|---|---|---|---|---|")
    for preset in args.presets:
        for seed in args.seeds:
            cfg = load_config(preset, [f"training.seed={seed}", "training.iterations=6000", "training.checkpoint_every=3000",
                                       *args.overrides])

            def report(iteration: int, model, preset=preset, seed=seed) -> None:
                s = servo_report(model).summary()
                print(f"| {preset} | {seed} | {iteration} | {s['success_rate']:.0%} | {s['e_mean_mm']:.1f} | "
                      f"{s['direction_error_deg']:.1f} | {s['xi']:.2f} |", flush=True)

            train(cfg, on_checkpoint=report)


if __name__ == "__main__":
    main()
