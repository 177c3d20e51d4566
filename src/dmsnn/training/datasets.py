"""Training samples (theta, xdot, thetadot) for the differential map.

Two schemes (config ``training.data``):

``"paper"`` (§III-B): random joint angles uniform in the joint ranges, a random unit
task velocity (uniform direction), and theta_dot = J#(theta) xdot from the regularised
pseudo-inverse.

``"babbling"`` (§II-D): the arm moves in joint space toward random joint targets with
omega_d = kappa_theta e_theta / ||e_theta||, kappa_theta drawn uniformly in a range for
each target; the sensor is sampled at a fixed rate and xdot is the finite difference of
the observed task positions (what a camera would see), theta_dot the commanded velocity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..progress import progress_bar
from ..robots import Kinematics, regularized_pinv


@dataclass(frozen=True)
class Samples:
    """Aligned training samples; row k is one training iteration's stimulus."""

    theta: np.ndarray  # (n, n_joints) rad
    xdot: np.ndarray  # (n, task_dim) m/s
    thetadot: np.ndarray  # (n, n_joints) rad/s

    def __len__(self) -> int:
        return self.theta.shape[0]

    def __post_init__(self) -> None:
        n = self.theta.shape[0]
        if self.xdot.shape[0] != n or self.thetadot.shape[0] != n:
            raise ValueError("theta, xdot and thetadot must have the same number of rows")
        for name in ("theta", "xdot", "thetadot"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"training samples: {name} contains NaN or inf")


def cycled(samples: Samples, n: int) -> Samples:
    """Exactly ``n`` samples: the first ``n``, repeating the stream from the start if it is shorter."""
    idx = np.arange(n) % len(samples)
    return Samples(samples.theta[idx], samples.xdot[idx], samples.thetadot[idx])


def random_directions(rng: np.random.Generator, n: int, dim: int) -> np.ndarray:
    """Unit vectors uniform on the (dim-1)-sphere, shape (n, dim)."""
    g = rng.standard_normal((n, dim))
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def draw_postures(robot: Kinematics, rng: np.random.Generator, n: int, edge_margin: float = 0.0) -> np.ndarray:
    """``n`` joint vectors (rad), shape (n, n_joints): uniform over each range widened by ``edge_margin`` of its
    length at both ends, then clipped to the range, so that a share ``2 m / (1 + 2 m)`` of each joint's draws lies
    on a limit. 0 is the paper's scheme (uniform over the range: ``robot.sample_joints``, the same draws).

    Why: a kernel code averages the samples around each centre, and next to a limit they all lie on one side, which
    biases the learned map there (docs/layouts.md measures it); samples on the limit itself balance it.
    """
    if not (np.isfinite(edge_margin) and 0 <= edge_margin <= 1):
        raise ValueError(f"edge_margin must be in [0, 1], got {edge_margin}")
    if edge_margin == 0:
        return robot.sample_joints(rng, n)
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    pad = edge_margin * (hi - lo)
    return np.clip(rng.uniform(lo - pad, hi + pad, size=(n, robot.n_joints)), lo, hi)


def paper_samples(
    robot: Kinematics,
    n: int,
    rng: np.random.Generator,
    speed_m_s: float = 1.0,
    progress: bool = False,
    edge_margin: float = 0.0,
) -> Samples:
    """The paper's 2-DOF scheme: random theta, random xdot of norm ``speed_m_s``, theta_dot = J# xdot.

    ``progress``: a bar on stderr (millions of samples take minutes). ``edge_margin``: :func:`draw_postures`.
    """
    theta = draw_postures(robot, rng, n, edge_margin)
    xdot = speed_m_s * random_directions(rng, n, robot.task_dim)
    pairs = progress_bar(zip(theta, xdot), show=progress, desc="samples", unit="sample", total=n)
    thetadot = np.stack([regularized_pinv(robot.jacobian(q)) @ x for q, x in pairs])
    return Samples(theta, xdot, thetadot)


def babbling_samples(
    robot: Kinematics,
    n: int,
    rng: np.random.Generator,
    kappa_range_rad_s: tuple[float, float] = (0.2, 1.0),
    sample_rate_hz: float = 25.0,
    target_tolerance_rad: float = 1e-3,
    progress: bool = False,
    edge_margin: float = 0.0,
) -> Samples:
    """Joint-space motor babbling sampled at ``sample_rate_hz``; xdot from observed positions (``progress``: a bar).

    ``edge_margin``: the start and the targets are drawn by :func:`draw_postures` (some on the limits).
    """
    dt = 1.0 / sample_rate_hz
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    q = draw_postures(robot, rng, 1, edge_margin)[0]
    target = draw_postures(robot, rng, 1, edge_margin)[0]
    kappa = rng.uniform(*kappa_range_rad_s)
    theta, xdot, thetadot = [], [], []
    x = robot.fk(q)
    bar = progress_bar(show=progress, desc="babbling", unit="sample", total=n)
    while len(theta) < n:
        err = target - q
        dist = np.linalg.norm(err)
        if dist < target_tolerance_rad:
            target = draw_postures(robot, rng, 1, edge_margin)[0]
            kappa = rng.uniform(*kappa_range_rad_s)
            continue
        omega = kappa * err / dist
        step = omega * dt
        if np.linalg.norm(step) > dist:  # land on the target instead of overshooting
            omega = err / dt
        q_next = np.clip(q + omega * dt, lo, hi)
        x_next = robot.fk(q_next)
        theta.append(q.copy())
        xdot.append((x_next - x) / dt)
        thetadot.append(omega)
        bar.update(1)
        q, x = q_next, x_next
    bar.close()
    return Samples(np.array(theta), np.array(xdot), np.array(thetadot))
