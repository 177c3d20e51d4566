"""Leaving a joint limit as pinv(J) does: the task velocity re-solved on the joints that can still move.

With the joints held to their ranges (:mod:`.joint_limits`), a learned map that is not the arm's inverse can
command a held joint outward while the free joints' share of the command does not point at the target: the arm
stops on the limit short of it. pinv(J) slides along the limit because the free joints' part of its command is the
least-squares solution for them alone. :class:`LimitSlide` gives a learned controller the same step without a
kinematic model: it keeps a Broyden estimate of the task Jacobian from what the loop senses each period (the joint
step applied and the task-space step seen), and in a period in which a joint is held it replaces the command of the
other joints by ``pinv(J_est[:, free]) v_d`` (:func:`resolve_on_free_joints`). In periods where no joint is held
the controller's command is passed on untouched, so a trial that never meets a limit is the same bit for bit.
"""

from __future__ import annotations

import numpy as np

from ..robots import regularized_pinv
from .broyden import broyden_update


def resolve_on_free_joints(
    qdot: np.ndarray, v_desired: np.ndarray, jacobian: np.ndarray, held: np.ndarray, eps: float = 1e-5
) -> np.ndarray:
    """``qdot`` (rad/s) with its ``held`` joints (bool per joint) set to 0 and the others re-solved for
    ``v_desired`` (task units/s) by least squares on ``jacobian``'s (task × joints) free columns: the free joints
    do what they can of v_d alone. With every joint held, all zeros."""
    held = np.asarray(held, dtype=bool)
    out = np.zeros_like(np.asarray(qdot, dtype=float))
    free = ~held
    if free.any():
        out[free] = regularized_pinv(np.asarray(jacobian, dtype=float)[:, free], eps) @ np.asarray(v_desired, float)
    return out


class LimitSlide:
    """A model-free slide along the joint limits: a sensed Jacobian estimate and the re-solve of a held period.

    ``observe`` gets each period's applied joint step (rad) and the task-space step the sensor saw (task units);
    Broyden's update ``J += (dx - J dq) dqᵀ / |dq|²`` makes the estimate exact along the last step and leaves it
    unchanged across it (a period in which one joint moves alone, the others held, measures that joint's column
    exactly, to first order in the step). The estimate starts at zero; the loop makes one per trial."""

    def __init__(self, n_joints: int, task_dim: int) -> None:
        self.jacobian = np.zeros((task_dim, n_joints))

    def observe(self, dq: np.ndarray, dx: np.ndarray) -> None:
        """Broyden's update from one period's applied joint step ``dq`` (rad) and sensed task step ``dx``."""
        dq = np.asarray(dq, dtype=float)
        if float(dq @ dq) > 0.0:
            self.jacobian = broyden_update(self.jacobian, dq, np.asarray(dx, dtype=float))

    def command(self, qdot: np.ndarray, v_desired: np.ndarray, held: np.ndarray) -> np.ndarray:
        """The command for a period in which the ``held`` joints (bool per joint) are stopped at a limit; the
        controller's own ``qdot`` while a free joint has not moved yet this trial (its column is still unknown)."""
        held = np.asarray(held, dtype=bool)
        if not np.all(np.any(self.jacobian[:, ~held] != 0.0, axis=0)):
            return np.asarray(qdot, dtype=float)
        return resolve_on_free_joints(qdot, v_desired, self.jacobian, held)
