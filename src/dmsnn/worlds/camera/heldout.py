"""The UR3 held-out protocol: retrain on a recorded babbling run, servo with ground-truth marker positions.

Instead of rendering each control frame and tracking the marker, the servo loop reads the
marker's true camera-frame position from the simulator (an oracle tracker); only the targets
are rendered once each, as in :func:`~.scene.make_targets`. A 40-target run
takes seconds: fast enough to compare settings (``benchmarks/ur3_heldout.py``, ``dmsnn sweep``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...control.controllers import DmsnnController
from ...control.protocol import run_targets
from ...control.visual_servo import VisualServoSettings, summarize
from ...robots import make_robot
from ...sensing import CameraPose, Frame, Observation
from ...sensing.latency import Latency
from ...settings_tree import load_settings
from ...trained import TrainedModel
from ...training.datasets import Samples
from ...training.trainer import train_samples
from .scene import make_scene, make_targets
from .world import CameraTrials, ServoTask


@dataclass(frozen=True)
class OracleFrame(Frame):
    """A frame that renders nothing but carries the marker's true observation when it was taken."""

    observation: Observation | None = None


class OracleCamera:
    """A camera that renders nothing: each frame holds the marker's true observation at its time (so a delayed
    frame holds an old one); paired with :class:`OracleTracker`."""

    def __init__(self, scene: Any) -> None:
        self.scene = scene
        self.intrinsics = scene.intrinsics

    def capture(self) -> OracleFrame:
        p_cam = self.scene.world_to_camera(self.scene.marker_world())
        u, v = self.scene.intrinsics.project(p_cam)
        seen = Observation(u, v, float(p_cam[2]), p_cam, 0.0)
        return OracleFrame(None, None, self.intrinsics, self.scene.time_s, seen)

    @property
    def camera_pose(self) -> CameraPose:
        return self.scene.camera_pose

    def move_camera(self, pose: CameraPose) -> None:
        """Move the scene's camera, whose ground truth :class:`OracleTracker` reads."""
        self.scene.move_camera(pose)


class OracleTracker:
    """The marker's true camera-frame position (m) and pixel when the frame was taken, read from the simulator."""

    def __init__(self, scene: Any) -> None:
        self.scene = scene

    def detect(self, frame: OracleFrame) -> Observation:
        if frame.observation is None:
            raise ValueError("the oracle tracker reads frames of an OracleCamera")
        return frame.observation


def retrain(cfg: Mapping[str, Any], data: Mapping[str, np.ndarray]) -> TrainedModel:
    """Train ``cfg`` on a recorded babbling run (``theta``, ``xdot``, ``thetadot`` of :func:`.load_dataset`)."""
    robot = make_robot(cfg["robot"])
    samples = Samples(data["theta"], data["xdot"], data["thetadot"])
    return train_samples(load_settings(cfg), robot.joint_ranges_rad, samples).model


def oracle_servo(cfg: Mapping[str, Any], scene: Any, model: TrainedModel) -> dict[str, Any]:
    """The DMSNN servoed to ``visual_servo.targets`` targets of ``visual_servo.seed`` with the oracle tracker.

    Returns :func:`~dmsnn.control.visual_servo.summarize` of the trials (success rate, median time
    to reach in s, final errors in px and, spatial, mm). The frames arrive with ``cfg``'s sensor latency
    (``servo.sensor_delay_ms``).
    """
    robot = make_robot(cfg["robot"])
    settings = VisualServoSettings.from_config(cfg)
    sensor = Latency.from_config(cfg).line(settings.period_s)
    camera, tracker = OracleCamera(scene), OracleTracker(scene)
    world = CameraTrials(scene, camera, tracker, settings, robot.joint_ranges_rad, scene.place, sensor=sensor)
    tasks = [ServoTask(start, target) for start, target in make_targets(cfg, scene, robot)]
    trials = run_targets(world, {"dmsnn": DmsnnController(model)}, tasks)["dmsnn"]
    return summarize(trials, settings.spatial)


def heldout_metrics(cfg: Mapping[str, Any], data: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """Retrain ``cfg`` on ``data`` and servo with the oracle: the metrics of one UR3 run of ``dmsnn sweep``."""
    model = retrain(cfg, data)
    scene = make_scene(cfg)
    try:
        summary = oracle_servo(cfg, scene, model)
    finally:
        scene.close()
    return {**summary, "layout": model.layout.name, "n_neurons": model.spec.n_neurons}
