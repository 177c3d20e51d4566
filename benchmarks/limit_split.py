"""How much of a preset's path error comes from targets whose straight line leaves the joint ranges.

    python benchmarks/limit_split.py panda-kinematic [ur5e-kinematic ...] [--seeds 0 1 2] [--set key=value ...]

For each training seed: the servo protocol (one repeat per target) with the DMSNN and with pinv(J). A target is
"limit-free" when pinv(J), the exact resolved-rate controller, reaches it without a joint ever being held at its
range; on the others even pinv(J) must leave the straight line (it slides along a limit). The script prints
e_mean (Algorithm 2, successful trials) over all targets, over the limit-free ones and over the rest, for both
controllers, and how many trials touched a limit. The split is a property of the targets and ranges, not of the
network: it says how far a path goal can be met by any controller that holds the joints to their ranges.
"""

from __future__ import annotations

import argparse

import numpy as np

from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.worlds import servo_report


def e_mean_mm(trials: list, idx: list[int]) -> float:
    ok = [trials[i].max_deviation_m for i in idx if trials[i].success]
    return 1e3 * float(np.mean(ok)) if ok else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    for preset in args.presets:
        for seed in args.seeds:
            model = train(load_settings(preset, [*args.overrides, f"training.seed={seed}"])).model
            dm, pv = (servo_report(model, kind, {"repeats": 1}).trials for kind in ("dmsnn", "pinv"))
            free = [i for i, t in enumerate(pv) if not t.touched_limit]
            held = [i for i in range(len(pv)) if i not in free]
            print(
                f"{preset} seed {seed}: {len(held)}/{len(pv)} targets make pinv(J) touch a limit | DMSNN e_mean "
                f"{e_mean_mm(dm, list(range(len(dm)))):.1f} mm (limit-free {e_mean_mm(dm, free):.1f}, others "
                f"{e_mean_mm(dm, held):.1f}), success {np.mean([t.success for t in dm]):.0%}, "
                f"{sum(t.touched_limit for t in dm)} trials touched a limit | pinv e_mean "
                f"{e_mean_mm(pv, list(range(len(pv)))):.1f} mm (limit-free {e_mean_mm(pv, free):.1f}, "
                f"others {e_mean_mm(pv, held):.1f})",
                flush=True,
            )


if __name__ == "__main__":
    main()
