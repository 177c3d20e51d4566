"""Held-out check for UR3 settings: retrain on a recorded babbling run, servo with ground-truth marker positions.

    python benchmarks/ur3_heldout.py DIR [--seeds 300,400,500,600] [--targets 40] [--set KEY=VALUE ...]

DIR is written by `dmsnn reproduce ur3-*` (DIR/model.npz for the config, DIR/babbling.npz for the
data). The model is retrained on the babbling data with the overrides applied, then servoed in
MuJoCo to `--targets` targets per servo seed. Instead of rendering each frame and tracking the
marker, the loop reads the marker's true camera-frame position (an oracle tracker), so a
40-target run takes seconds: fast enough to compare settings. Use servo seeds that the reported
results do not use (the README reports seeds 100 and 200).
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from dmsnn.config import apply_overrides, validate
from dmsnn.control.controllers import DmsnnController
from dmsnn.control.visual_servo import (
    VisualServoSettings,
    summarize,
    visual_servo_trial,
)
from dmsnn.experiments import ur3
from dmsnn.modelio import load_model
from dmsnn.robots import make_robot
from dmsnn.sensing import Frame, Observation
from dmsnn.sim.mujoco_ur3 import MujocoUR3
from dmsnn.training.datasets import Samples
from dmsnn.training.trainer import train_samples


class OracleCamera:
    """A camera that renders nothing; paired with :class:`OracleTracker`."""

    def __init__(self, scene: MujocoUR3) -> None:
        self.scene = scene
        self.intrinsics = scene.intrinsics

    def capture(self) -> Frame:
        return Frame(None, None, self.intrinsics, self.scene.time_s)


class OracleTracker:
    """The marker's true camera-frame position and pixel, read from the simulator."""

    def __init__(self, scene: MujocoUR3) -> None:
        self.scene = scene

    def detect(self, frame: Frame) -> Observation:
        p_cam = self.scene.world_to_camera(self.scene.marker_world())
        u, v = self.scene.intrinsics.project(p_cam)
        return Observation(u, v, float(p_cam[2]), p_cam, 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--seeds", default="300,400,500,600", help="servo seeds, comma-separated")
    ap.add_argument("--targets", type=int, default=40)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    base = load_model(f"{args.dir}/model.npz")
    cfg = copy.deepcopy(base.config)
    apply_overrides(cfg, args.overrides)
    cfg = validate(cfg)
    data = ur3.load_dataset(f"{args.dir}/babbling.npz", cfg)
    robot = make_robot(cfg["robot"])
    t0 = time.perf_counter()
    model = train_samples(cfg, robot.joint_ranges_rad, Samples(data["theta"], data["xdot"], data["thetadot"])).model
    print(f"retrained with {args.overrides or 'the saved config'} in {time.perf_counter() - t0:.0f} s")
    scene = ur3.make_scene(cfg)
    settings = VisualServoSettings.from_config(cfg)
    controller = DmsnnController(model)
    rates = []
    for seed in (int(s) for s in args.seeds.split(",")):
        cfg["visual_servo"].update(seed=seed, targets=args.targets)
        trials = []
        for start, target in ur3.make_targets(cfg, scene, robot):
            scene.reset(np.rad2deg(robot.full(start)))
            trials.append(
                visual_servo_trial(
                    scene, OracleCamera(scene), OracleTracker(scene), controller, robot.active, target, settings
                )
            )
        s = summarize(trials, settings.spatial)
        rates.append(s["success_rate"])
        print(
            f"servo seed {seed}: success {s['success_rate']:.0%} of {args.targets}, median time to reach "
            f"{s['median_time_to_reach_s']:.2f} s"
        )
    scene.close()
    print(f"mean success {np.mean(rates):.1%}")


if __name__ == "__main__":
    main()
