"""The camera world: an arm of the controlled joints and a camera, simulated or real, servoed in the image
(:func:`~.visual_servo.visual_servo_trial`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...control.controllers import Controller
from ...control.observer import ServoObserver
from ...control.visual_servo import VisualServoSettings, VisualTrial, reached, visual_servo_trial
from ...errors import SensorError
from ...sensing import Camera, MarkerTracker, Observation, RobotArm
from ...sensing.latency import DelayedCamera, DelayLine


@dataclass(frozen=True)
class ServoTask:
    """One trial: go to ``start`` (rad, the controlled joints; None: from where the arm stands), servo to
    ``target``."""

    start: np.ndarray | None
    target: Observation


@dataclass
class CameraTrials:
    """``arm`` seen by ``camera`` through ``tracker``, servoed with ``settings``, every command clipped at
    ``joint_ranges_rad`` (None: unclipped).

    ``go_to(q)`` brings the arm to a task's start: a simulator's placement (``scene.place``) or a commanded motion
    (:func:`~dmsnn.worlds.camera.babbling.move_to`). ``gif_of``/``gif_stride``: the first trial of that controller
    keeps every ``gif_stride``-th frame (for the GIF of a reproduction). ``observer``: shown every period (None: no
    one). ``sensor``: every frame reaches the loop through this delay line (None: at once); a trial it delayed
    succeeds only if a fresh frame at its end shows the marker at the target too (the loop stopped on an old frame).
    ``realtime_arm``: the arm's ``wait`` is wall time (a real arm), for the loop's clock."""

    arm: RobotArm
    camera: Camera
    tracker: MarkerTracker
    settings: VisualServoSettings
    joint_ranges_rad: np.ndarray | None
    go_to: Callable[[np.ndarray], None]
    gif_of: str | None = None
    gif_stride: int = 0
    observer: ServoObserver | None = None
    sensor: DelayLine | None = None
    realtime_arm: bool = False

    def trial(self, name: str, controller: Controller, task: ServoTask, index: int) -> VisualTrial:
        if task.start is not None:
            self.go_to(task.start)
        stride = self.gif_stride if (name == self.gif_of and index == 0) else 0
        camera: Camera = self.camera
        if self.sensor is not None:
            self.sensor.reset()
            camera = DelayedCamera(self.camera, self.sensor)
        trial = visual_servo_trial(
            self.arm,
            camera,
            self.tracker,
            controller,
            task.target,
            self.settings,
            gif_stride=stride,
            joint_ranges_rad=self.joint_ranges_rad,
            observer=self.observer,
            index=index,
            realtime_arm=self.realtime_arm,
        )
        if self.sensor is not None and trial.success:
            try:
                there = reached(self.tracker.detect(self.camera.capture()), task.target, self.settings)
            except SensorError:
                there = False
            if not there:
                trial.success, trial.time_to_reach_s = False, float("nan")
        return trial
