"""How a sample is presented to the network: one definition for training, control and online learning.

Three things, each fitted from the training samples alone (no kinematic model):

- the xdot bundles code z = T xdot, where T whitens the task velocities (``network.xdot_whitening``; identity
  otherwise: :func:`whitening_transform`);
- speeds: the map is linear in the velocity, so the layout may bring the training pairs to one speed
  (:meth:`Layout.speed_gain`, theta_dot scaled alike), and at control time and in online learning a velocity is
  brought to the reference speed (the median coded training speed) and the decoded theta_dot scaled back;
- the control-time weight scale (:meth:`Layout.control_weight_scale`): the control network uses the learned
  weights times it.

Training fits it (:func:`fit_presentation`), the trained model owns it (``TrainedModel.presentation``), the
controller presents commands with :meth:`Presentation.command` and the online learner its observed pairs with
:meth:`Presentation.taught`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import Weights
from ..model.layouts import Layout
from .datasets import Samples, cycled


@dataclass(frozen=True, eq=False)
class Presentation:
    """The coding transform (task_dim, task_dim), the reference speed (m/s, coded), the control weight scale."""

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


def whitening_transform(xdot: np.ndarray) -> np.ndarray:
    """Symmetric (ZCA) whitening T of the task velocities, scaled to keep their RMS speed.

    Each xdot bundle can only learn its marginal relation E[theta_dot | xdot_k]; the network
    adds these over bundles, which equals the joint relation only when the xdot components
    are uncorrelated. Joint-space babbling makes them correlated (on the UR3 the image-x and
    depth velocities, corr ≈ 0.4). T = s M^(-1/2), M = E[xdot xdot^T] (the second moment: the
    map has no offset), makes T M T^T = s^2 I; the symmetric root is the decorrelating
    transform closest to the identity, so bundle k still codes mostly axis k; s^2 = trace(M)/n
    keeps the coded values in m/s at the data's RMS scale. Computed from the babbling data
    only: no kinematic model enters.
    """
    moment = xdot.T @ xdot / len(xdot)
    ev, vec = np.linalg.eigh(moment)
    if not ev[0] > 1e-12 * ev[-1]:
        raise ValueError(
            f"network.xdot_whitening needs task velocities along every axis; the data's second moment has "
            f"eigenvalues {ev.tolist()} (m/s)^2 (an axis the babbling never moves)"
        )
    return np.sqrt(ev.mean()) * (vec / np.sqrt(ev)) @ vec.T


def conditioned(layout: Layout, samples: Samples, n: int) -> Samples:
    """``samples`` scaled as ``layout`` presents them (:meth:`Layout.speed_gain`), cycled back to ``n`` if any
    were dropped."""
    gain = layout.speed_gain(samples.xdot)
    if gain is None:
        return samples
    keep = gain > 0
    g = gain[keep, None]
    return cycled(Samples(samples.theta[keep], samples.xdot[keep] * g, samples.thetadot[keep] * g), n)


def fit_presentation(layout: Layout, samples: Samples, n: int, whiten: bool) -> tuple[Presentation, Samples]:
    """The presentation fitted to ``n`` training samples (``whiten``: ``network.xdot_whitening``), and the samples
    as the bundles code them: xdot transformed, conditioned by the layout."""
    transform = whitening_transform(samples.xdot) if whiten else np.eye(samples.xdot.shape[1])
    coded = conditioned(layout, Samples(samples.theta, samples.xdot @ transform.T, samples.thetadot), n)
    speed = float(np.median(np.linalg.norm(coded.xdot, axis=1)))
    return Presentation(transform, speed, layout.control_weight_scale()), coded
