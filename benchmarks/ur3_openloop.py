"""Open-loop check of a trained UR3 model: achieved camera-frame velocity for pure commands along each axis.

    python benchmarks/ur3_openloop.py DIR      # DIR written by `dmsnn reproduce ur3-*` (needs DIR/model.npz)

For 30 random postures and each camera axis x_k, feed v_d = +-0.05 m/s along x_k, let the
network settle for 10 control periods at that posture, and report the gain of J_cam theta_dot
along x_k (1 = exact) and the angle between commanded and achieved velocity, for the DMSNN and
the linear map. J_cam (the true camera rotation x the UR3 Jacobian) is used only to measure.
"""

from __future__ import annotations

import sys

import numpy as np

from dmsnn.control.controllers import DmsnnController, LinearMapController
from dmsnn.modelio import load_model
from dmsnn.robots import make_robot
from dmsnn.worlds.camera import make_scene


def main(out_dir: str, postures: int = 30, speed: float = 0.05) -> None:
    model = load_model(f"{out_dir}/model.npz")
    cfg = model.settings.to_dict()
    robot = make_robot(cfg["robot"])
    scene = make_scene(cfg)
    rot = scene.camera_rotation_cv
    scene.close()
    dims = model.task_dim
    rng = np.random.default_rng(5)
    qs = robot.sample_joints(rng, postures)
    for name, ctrl in (("dmsnn", DmsnnController(model)), ("linear", LinearMapController(model.linear_map))):
        for k in range(dims):
            gains, angles = [], []
            for q in qs:
                jac = (rot.T @ robot.jacobian(q))[:dims]
                for sign in (1.0, -1.0):
                    v = np.zeros(dims)
                    v[k] = sign * speed
                    ctrl.reset(q)
                    for _ in range(10):
                        qdot = ctrl.command(q, v)
                    a = jac @ qdot
                    gains.append(a @ v / speed**2)
                    angles.append(np.degrees(np.arccos(np.clip(a @ v / (np.linalg.norm(a) * speed + 1e-12), -1, 1))))
            print(
                f"{name} axis x{k + 1}: gain median {np.median(gains):.2f} (min {np.min(gains):.2f}); "
                f"angle median {np.median(angles):.0f} deg (max {np.max(angles):.0f})"
            )


if __name__ == "__main__":
    main(sys.argv[1])
