"""What a servo loop shows an observer (a live viewer, a recorder) every control period, without depending on it.

The loops (:func:`~.servo.servo_trial`, :func:`~.visual_servo.visual_servo_trial` and the cable world's
shape loop) take an optional :class:`ServoObserver` and call it at the start of a trial, once per period and at
the end; they never import what the observer does with it (``dmsnn.viewer`` logs it to Rerun). A record is built
only when an observer is given, so the loop's core costs nothing extra without one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .controllers import Controller


@dataclass(frozen=True)
class StepRecord:
    """One control period: its ``index`` in the trial and time ``time_s`` (s) since the trial started, the joint
    angles ``q`` (rad; the cable world: the gripper pose, m, m, rad), the desired task velocity ``v_desired`` (the
    world's task units per second), the controller's command ``commanded`` and the one sent after the joint
    limits ``applied`` (rad/s; None where the period ended the trial before a command)."""

    index: int
    time_s: float
    q: np.ndarray
    v_desired: np.ndarray | None
    commanded: np.ndarray | None
    applied: np.ndarray | None


@dataclass(frozen=True, kw_only=True)
class KinematicStep(StepRecord):
    """A period of the kinematic world: the end effector at ``position_m`` and the ``target_m`` (m, task space)."""

    position_m: np.ndarray
    target_m: np.ndarray


@dataclass(frozen=True, kw_only=True)
class CameraStep(StepRecord):
    """A period of the camera world: the camera's ``rgb`` frame (H, W, 3) uint8, the tracked marker at
    ``marker_px`` (u, v; px) and ``marker_m`` (camera frame, m), the ``target_px`` (u, v; px) and the depth error
    ``depth_error_m`` (m; NaN for the planar task's target, which has no depth)."""

    rgb: np.ndarray
    marker_px: tuple[float, float]
    marker_m: np.ndarray
    target_px: tuple[float, float]
    depth_error_m: float


@dataclass(frozen=True, kw_only=True)
class CableStep(StepRecord):
    """A period of the cable world: the sensed centre line ``contour_m`` (n, 2; x, z in m), the target shape
    ``target_m`` (m, 2) and the contour RMS between them ``rms_m`` (m)."""

    contour_m: np.ndarray
    target_m: np.ndarray
    rms_m: float


@runtime_checkable
class ServoObserver(Protocol):
    """Told what a servo loop does: ``trial_started`` before the first period of trial ``index`` (the
    protocol's task index) of ``controller``, ``step`` every period, ``trial_ended`` with the loop's trial
    result (the world's own type: :class:`~.servo.Trial`, :class:`~.visual_servo.VisualTrial`, the cable's
    ``TrialResult``)."""

    def trial_started(self, controller: Controller, index: int) -> None: ...

    def step(self, record: StepRecord) -> None: ...

    def trial_ended(self, result: Any) -> None: ...
