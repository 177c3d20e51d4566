"""Fig. servo_2d: trained models servoed in the kinematic world to one target (the protocol itself is
:mod:`dmsnn.worlds.kinematic`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..control import ServoSettings, servo_trial, trial_pairs
from ..trained import TrainedModel
from ..worlds.kinematic import make_controller
from . import figures


def servo_2d_figure(models: Sequence[tuple[str, TrainedModel]], out: Path) -> Path:
    """Fig. servo_2d: each labelled model driven to the first target of its servo seed (the first with arrows)."""
    (label, first), *rest = models
    robot = first.robot
    q0, xd = trial_pairs(robot, 1, first.settings.servo.seed)[0]
    settings = ServoSettings.from_config(first.settings.to_dict())
    trial = servo_trial(robot, make_controller(first), q0, xd, settings)
    others = [(name, servo_trial(robot, make_controller(m), q0, xd, settings).path) for name, m in rest]
    arm = robot.joint_positions(q0) if hasattr(robot, "joint_positions") else None
    return figures.plot_servo_2d(
        trial.path, trial.target_x, trial.v_desired, trial.v_achieved, out, arm_points=arm, label=label, others=others
    )
