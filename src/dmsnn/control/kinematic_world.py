"""The kinematic world: a :class:`Kinematics` model servoed in closed loop (:func:`~.servo.servo_trial`), and the
paper's protocol in it (:func:`run_protocol`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..robots import Kinematics
from .controllers import Controller
from .protocol import run_targets
from .servo import ServoReport, ServoSettings, Trial, servo_trial, trial_pairs

MAX_TRIAL_BYTES = 4 * 2**30


@dataclass(frozen=True)
class KinematicWorld:
    """``robot`` servoed with ``settings``; a task is a (start joints (rad), target position (m)) pair, as
    :func:`~.servo.trial_pairs` draws them."""

    robot: Kinematics
    settings: ServoSettings

    def trial(self, name: str, controller: Controller, task: tuple[np.ndarray, np.ndarray], index: int) -> Trial:
        q_start, x_target = task
        return servo_trial(self.robot, controller, q_start, x_target, self.settings, target_index=index)


def run_protocol(
    robot: Kinematics,
    controller: Controller,
    settings: ServoSettings,
    n_targets: int,
    repeats: int,
    seed: int,
    progress: bool = False,
) -> ServoReport:
    """The paper's protocol: ``repeats`` servo runs to each of ``n_targets`` seeded random targets.

    Refused (ConfigError) before it starts when the trials could hold more than
    :data:`MAX_TRIAL_BYTES` (each keeps its path and velocities, up to ``max_steps`` rows).
    """
    need = n_targets * repeats * (settings.max_steps + 1) * 3 * robot.task_dim * 8
    if need > MAX_TRIAL_BYTES:
        raise ConfigError(
            f"servo.targets x servo.repeats (--targets x --repeats) = {n_targets} x {repeats} trials of up to "
            f"{settings.max_steps} steps could need {need / 2**30:.1f} GiB (limit {MAX_TRIAL_BYTES / 2**30:.0f} GiB)"
        )
    tasks = trial_pairs(robot, n_targets, seed)
    trials = run_targets(KinematicWorld(robot, settings), {controller.name: controller}, tasks, repeats, progress)
    return ServoReport(controller.name, trials[controller.name])
