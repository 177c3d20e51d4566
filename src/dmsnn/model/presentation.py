"""How a sample is presented to the network: one definition for training, control and online learning.

Three things, each fitted from the training samples alone (no kinematic model):

- the xdot bundles code z = T xdot, where T whitens the task velocities (``network.xdot_whitening``; identity
  otherwise: :func:`dmsnn.training.presentation_fit.whitening_transform`), or maps them onto a subspace
  (``network.xdot_subspace``): their principal directions (:func:`dmsnn.training.presentation_fit.subspace_transform`)
  or the rows of their least-squares map to the joint velocities (``network.xdot_basis = "regression"``:
  :func:`dmsnn.training.presentation_fit.regression_transform`);
- speeds: the map is linear in the velocity, so the layout may bring the training pairs to one speed
  (:meth:`Layout.speed_gain`, theta_dot scaled alike), and at control time and in online learning a velocity is
  brought to the reference speed (the median coded training speed) and the decoded theta_dot scaled back;
- the control-time weight scale (:meth:`Layout.control_weight_scale`): the control network uses the learned
  weights times it.

Training fits it (:func:`dmsnn.training.presentation_fit.fit_presentation`), the trained model owns it
(``TrainedModel.presentation``), the controller presents commands with :meth:`Presentation.command` and the online
learner its observed pairs with :meth:`Presentation.taught`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .weights import Weights


@dataclass(frozen=True, eq=False)
class Presentation:
    """The coding transform (coded, task_dim), the reference speed (m/s, coded), the control weight scale."""

    xdot_transform: np.ndarray
    reference_speed_m_s: float
    weight_scale: float = 1.0

    def command(self, v_desired: np.ndarray) -> tuple[np.ndarray, float]:
        """A desired task velocity (m/s) as the velocity bundles take it, and the factor that scales the decoded
        theta_dot back (||T v|| / reference speed; 0 for a zero velocity, which is coded as it is)."""
        v = self.xdot_transform @ v_desired
        speed = float(np.linalg.norm(v))
        ref = self.reference_speed_m_s
        return (v * (ref / speed) if speed > 0 else v), speed / ref

    def taught(self, xdot: np.ndarray, thetadot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """An observed pair (xdot m/s, theta_dot rad/s, xdot not 0) at the reference speed, as a training pair."""
        z = self.xdot_transform @ xdot
        speed = float(np.linalg.norm(z))
        ref = self.reference_speed_m_s
        return z * (ref / speed), thetadot * (ref / speed)

    def control_weights(self, learned: Weights) -> Weights:
        """Learned weights as the control network uses them: x the control weight scale."""
        scale = self.weight_scale
        return learned if scale == 1.0 else Weights(scale * learned.exc, scale * learned.inh)
