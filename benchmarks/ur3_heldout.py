"""Held-out check for UR3 settings: retrain on a recorded babbling run, servo with ground-truth marker positions.

    python benchmarks/ur3_heldout.py DIR [--seeds 300,400,500,600] [--targets 40] [--set KEY=VALUE ...]

DIR is written by `dmsnn reproduce ur3-*` (DIR/model.npz for the config, DIR/babbling.npz for the
data). The model is retrained on the babbling data with the overrides applied, then servoed in
MuJoCo to `--targets` targets per servo seed. Instead of rendering each frame and tracking the
marker, the loop reads the marker's true camera-frame position (an oracle tracker), so a
40-target run takes seconds: fast enough to compare settings. Use servo seeds that the reported
results do not use (the README reports seeds 100 and 200). The protocol is
`dmsnn.worlds.camera.heldout`, which `dmsnn sweep` runs for UR3 configs.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from dmsnn.config import apply_overrides, validate
from dmsnn.modelio import load_model
from dmsnn.worlds import camera
from dmsnn.worlds.camera.heldout import oracle_servo, retrain


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--seeds", default="300,400,500,600", help="servo seeds, comma-separated")
    ap.add_argument("--targets", type=int, default=40)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    base = load_model(f"{args.dir}/model.npz")
    cfg = copy.deepcopy(base.settings.to_dict())
    apply_overrides(cfg, args.overrides)
    cfg = validate(cfg)
    data = camera.load_dataset(f"{args.dir}/babbling.npz", cfg)
    t0 = time.perf_counter()
    model = retrain(cfg, data)
    print(f"retrained with {args.overrides or 'the saved config'} in {time.perf_counter() - t0:.0f} s")
    scene = camera.make_scene(cfg)
    rates = []
    for seed in (int(s) for s in args.seeds.split(",")):
        cfg["visual_servo"].update(seed=seed, targets=args.targets)
        s = oracle_servo(cfg, scene, model)
        rates.append(s["success_rate"])
        print(
            f"servo seed {seed}: success {s['success_rate']:.0%} of {args.targets}, median time to reach "
            f"{s['median_time_to_reach_s']:.2f} s"
        )
    scene.close()
    print(f"mean success {np.mean(rates):.1%}")


if __name__ == "__main__":
    main()
