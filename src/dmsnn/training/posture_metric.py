"""How much each joint changes the inverse differential map, from the training samples alone.

The conjunctive layout's centres code spreads its posture centres over the joint box; a joint
that barely changes theta_dot = J#(theta) xdot (a wrist that only turns the flange, a joint
whose range is narrow) should not take a share of them. Fit the map to first order in the
posture, theta_dot ≈ (A_0 + sum_k z_k A_k) xdot with z_k the joint scaled to its range, by
least squares on the samples; the relevance of joint k is the size of A_k (Frobenius norm),
relative to the largest. No kinematic model enters: the samples are what the sensor saw.
"""

from __future__ import annotations

import numpy as np

from ..settings_tree import Settings
from .datasets import Samples

DECIMALS = 2  # the scales are recorded rounded: readable in the model's config, and the same on every CPU


def joint_relevance(samples: Samples, joint_ranges_rad: np.ndarray) -> np.ndarray:
    """Relevance in [0, 1] of each joint (the largest is 1), rounded to :data:`DECIMALS`, shape (n_joints,)."""
    theta, xdot, thetadot = samples.theta, samples.xdot, samples.thetadot
    lo, hi = joint_ranges_rad[:, 0], joint_ranges_rad[:, 1]
    z = (theta - lo) / (hi - lo) - 0.5
    n, m = theta.shape[1], xdot.shape[1]
    feats = np.concatenate([xdot] + [xdot * z[:, [k]] for k in range(n)], axis=1)
    coef, *_ = np.linalg.lstsq(feats, thetadot, rcond=None)
    size = np.array([np.linalg.norm(coef[m * (k + 1) : m * (k + 2)]) for k in range(n)])
    if not np.all(np.isfinite(size)) or size.max() <= 0:
        return np.ones(n)  # the map does not vary with the posture (or the data cannot say): equal scales
    return np.round(size / size.max(), DECIMALS)


def resolve_joint_scales(settings: Settings, samples: Samples, joint_ranges_rad: np.ndarray) -> Settings:
    """``settings`` with ``network.conjunctive.joint_scales = "data"`` replaced by the samples' relevance (returned
    unchanged in every other case), so that the model records what the layout used."""
    net = settings.network
    if net.layout != "conjunctive" or net.conjunctive.joint_scales != "data":
        return settings
    layout = settings.layout_for(samples.theta.shape[1], samples.xdot.shape[1])
    if layout.posture[0] != "centres":  # the product grid has no use for them
        return settings
    return settings.replace("network.conjunctive.joint_scales", joint_relevance(samples, joint_ranges_rad).tolist())
