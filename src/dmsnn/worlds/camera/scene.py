"""The MuJoCo scene: the only module of this package that knows the simulator.

:func:`make_scene` builds the simulated arm + D415 of a config from the robot's model file
(:class:`~dmsnn.robots.ArmFile`: the UR3's shipped MJCF, or an ``mjcf`` robot's file). The scene has the shape of
the real hardware: a :class:`RobotArm` of the controlled joints (the others commanded 0 rad/s, as ``URArm``
commands them) and a :class:`Camera`; the rest of the pipeline sees only those two. MuJoCo is imported here, on
first use: the rest of dmsnn runs without it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ...errors import ConfigError
from ...robots import Kinematics, arm_file_of, make_robot
from ...sensing import MarkerLost, MarkerTracker, Observation


def make_scene(cfg: Mapping[str, Any]):
    """The MuJoCo arm + camera for a config, the arm at its home posture (a ``MujocoCameraArm``)."""
    from .rendered_arm import MujocoCameraArm

    arm = arm_file_of(make_robot(cfg["robot"]))
    if arm is None:
        raise ConfigError(f"robot.kind {cfg['robot']['kind']!r} has no model file for the camera world to render")
    return MujocoCameraArm(arm, cfg["camera"], np.random.default_rng(cfg["training"]["seed"] + 7))


def true_camera_rotation(scene: Any) -> np.ndarray:
    """MuJoCo's base→camera rotation (columns: the OpenCV camera axes in the base frame): ground truth, which
    only reports compare with; the pipeline estimates the rotation from babbling instead."""
    return scene.camera_rotation_cv


def make_targets(cfg: Mapping[str, Any], scene: Any, robot: Kinematics) -> list[tuple[np.ndarray, Observation]]:
    """Simulator only: seeded (start joints, target observation) pairs, each target what the camera sees with
    the arm *placed* at a random pose. ``benchmarks/ur3_heldout.py`` uses it; the reproduction draws its targets
    from the babbling run instead (``servo_protocol.babbled_targets``), as a real robot must."""
    rng = np.random.default_rng(cfg["visual_servo"]["seed"])
    tracker = MarkerTracker.from_config(cfg["vision"])
    pairs = []
    while len(pairs) < cfg["visual_servo"]["targets"]:
        start, goal = robot.sample_joints(rng, 2)
        scene.place(goal)
        try:
            pairs.append((start, tracker.detect(scene.capture())))
        except MarkerLost:
            continue
    return pairs
