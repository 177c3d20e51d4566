"""A custom 7-joint arm passed as a Python object, with only ``network.layout=conjunctive`` set.

    python benchmarks/custom_arm.py [--seeds 0 1 2] [--servo-seed 100] [--targets 15] [--paper-loop] [--set k=v]

The arm is a KUKA LBR iiwa 14 R820 from its published DH table (standard convention), every joint over ±30°
around (0, 30, 0, -60, 0, 60, 0) deg, flange position as the task. For each training seed: train 6000
iterations (the protocol's count; no other setting), servo 15 targets with the DMSNN, pinv(J) and the linear
map, and print one JSON line (success, e_mean mm, direction error deg per controller; the joint scales the
data chose; the training time). The servo loop is the package's default for this arm ("auto": with 7 joints for
a 3-D task, the line pull and the shortfall integral). ``--paper-loop`` also servoes the same network with the
paper's loop (``servo.path_gain_per_s`` and ``servo.integral_gain_per_s`` 0; keys ``... paper loop``).
``--set``: config overrides after those (an older release's settings, to reproduce its figures).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from dmsnn.config import load_config
from dmsnn.robots import DHArm, DHTable
from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.worlds import servo_report

IIWA14 = DHTable.from_mapping(
    {
        "convention": "standard",
        "a_m": [0.0] * 7,
        "d_m": [0.36, 0.0, 0.42, 0.0, 0.4, 0.0, 0.126],
        "alpha_deg": [-90.0, 90.0, 90.0, -90.0, -90.0, 90.0, 0.0],
    }
)
HOME_DEG = np.array([0.0, 30.0, 0.0, -60.0, 0.0, 60.0, 0.0])
PAPER_LOOP = {"path_gain_per_s": 0.0, "integral_gain_per_s": 0.0}  # the two terms the paper's loop does not have


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--servo-seed", type=int, default=100)
    ap.add_argument("--targets", type=int, default=15)
    ap.add_argument("--paper-loop", action="store_true")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    arm = DHArm(IIWA14, np.stack([HOME_DEG - 30.0, HOME_DEG + 30.0], axis=1).tolist())
    for seed in args.seeds:
        cfg = load_config(
            None, ["network.layout=conjunctive", "training.iterations=6000", f"training.seed={seed}", *args.overrides]
        )
        t0 = time.perf_counter()
        run = train(load_settings(cfg), robot=arm)
        out = {
            "seed": seed,
            "servo_seed": args.servo_seed,
            "n_neurons": run.model.spec.n_neurons,
            "train_s": round(time.perf_counter() - t0, 1),
            "joint_scales": run.model.settings.get("network.conjunctive.joint_scales"),
        }
        protocol = {"targets": args.targets, "repeats": 1, "seed": args.servo_seed}
        loops = {"": protocol}
        if args.paper_loop:
            loops[" paper loop"] = {**protocol, **PAPER_LOOP}
        for suffix, servo in loops.items():
            for kind in ("dmsnn", "pinv", "linear"):
                s = servo_report(run.model, kind, servo).summary()
                out[kind + suffix] = {k: round(s[k], 3) for k in ("success_rate", "e_mean_mm", "direction_error_deg")}
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
