"""Fitting a presentation (:class:`~dmsnn.model.presentation.Presentation`) to the training samples: whitening
of the task velocities and the layout's speed conditioning."""

from __future__ import annotations

import numpy as np

from ..model.layouts import Layout
from ..model.presentation import Presentation
from .datasets import Samples, cycled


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
            f"eigenvalues {ev.tolist()} (m/s)^2 (an axis the babbling never moves; network.xdot_subspace = "
            '"joints" codes only the directions it moves)'
        )
    return np.sqrt(ev.mean()) * (vec / np.sqrt(ev)) @ vec.T


def subspace_transform(xdot: np.ndarray, dims: int, whiten: bool) -> np.ndarray:
    """The (dims, task_dim) map onto the ``dims`` principal directions of the task velocities (largest second
    moment first), whitened there when ``whiten`` (each coordinate at the RMS speed of the kept ones).

    Where the task space has more dimensions than the arm has joints (an object's shape features), the velocities
    the arm makes at one posture span at most n_joints directions, so the full second moment is (nearly)
    singular: its whitening would blow up noise, and coordinates that are exact mixtures of each other break the
    separate layout's sum of marginals. The principal directions carry the reachable velocities; decorrelated
    there, the marginals add up to the least-squares map. Each direction's sign is fixed (its largest component
    positive), so the same data gives the same transform on any machine."""
    moment = xdot.T @ xdot / len(xdot)
    ev, vec = np.linalg.eigh(moment)
    ev, vec = ev[::-1][:dims], vec[:, ::-1][:, :dims]
    if not ev[-1] > 1e-12 * ev[0]:
        raise ValueError(
            f"network.xdot_subspace = {dims} needs task velocities along {dims} directions; the data's second "
            f"moment has only {int(np.sum(ev > 1e-12 * ev[0]))} (eigenvalues {ev.tolist()} (m/s)^2)"
        )
    signs = np.sign(vec[np.argmax(np.abs(vec), axis=0), np.arange(dims)])
    basis = (vec * signs).T
    return np.sqrt(ev.mean()) * basis / np.sqrt(ev)[:, None] if whiten else basis


def regression_transform(linear: np.ndarray, xdot: np.ndarray, whiten: bool) -> np.ndarray:
    """The (n_joints, task_dim) map onto the rows of the least-squares map theta_dot ≈ A xdot (``linear``), whitened
    there when ``whiten``: z = A xdot is the babbling's linear estimate of each joint's velocity.

    The principal directions are the ones along which the task velocities vary most; where one joint moves the
    task far less than the others (a gripper's pitch moves a cable's shape about 100x less than its x or z), the
    principal directions after the first ones follow how the strong joints' directions turn over the workspace,
    not the weak joint, and the coded velocity barely sees it. A's rows are the task directions that predict each
    joint's velocity, the weak one included."""
    return whitening_transform(xdot @ linear.T) @ linear if whiten else linear


def conditioned(layout: Layout, samples: Samples, n: int) -> Samples:
    """``samples`` scaled as ``layout`` presents them (:meth:`Layout.speed_gain`), cycled back to ``n`` if any
    were dropped."""
    gain = layout.speed_gain(samples.xdot)
    if gain is None:
        return samples
    keep = gain > 0
    g = gain[keep, None]
    return cycled(Samples(samples.theta[keep], samples.xdot[keep] * g, samples.thetadot[keep] * g), n)


def fit_presentation(
    layout: Layout, samples: Samples, n: int, whiten: bool, dims: int, basis: str, linear: np.ndarray
) -> tuple[Presentation, Samples]:
    """The presentation fitted to ``n`` training samples (``whiten``: ``network.xdot_whitening``; ``dims``: the
    coordinates coded, :func:`~dmsnn.model.from_config.coded_dim`; ``basis``: ``network.xdot_basis``, with
    ``linear`` the least-squares map of the samples), and the samples as the bundles code them: xdot transformed,
    conditioned by the layout."""
    task_dim = samples.xdot.shape[1]
    if basis == "regression":
        transform = regression_transform(linear, samples.xdot, whiten)
    elif dims < task_dim:
        transform = subspace_transform(samples.xdot, dims, whiten)
    else:
        transform = whitening_transform(samples.xdot) if whiten else np.eye(task_dim)
    coded = conditioned(layout, Samples(samples.theta, samples.xdot @ transform.T, samples.thetadot), n)
    speed = float(np.median(np.linalg.norm(coded.xdot, axis=1)))
    return Presentation(transform, speed, layout.control_weight_scale()), coded
