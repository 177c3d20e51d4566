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
from tqdm import tqdm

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


def random_directions(rng: np.random.Generator, n: int, dim: int) -> np.ndarray:
    """Unit vectors uniform on the (dim-1)-sphere, shape (n, dim)."""
    g = rng.standard_normal((n, dim))
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def paper_samples(
    robot: Kinematics, n: int, rng: np.random.Generator, speed_m_s: float = 1.0, progress: bool = False
) -> Samples:
    """The paper's 2-DOF scheme: random theta, random xdot of norm ``speed_m_s``, theta_dot = J# xdot.

    ``progress``: a bar on stderr (millions of samples take minutes).
    """
    theta = robot.sample_joints(rng, n)
    xdot = speed_m_s * random_directions(rng, n, robot.task_dim)
    pairs = tqdm(zip(theta, xdot), total=n, desc="samples", unit="sample", disable=not progress, leave=False)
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
) -> Samples:
    """Joint-space motor babbling sampled at ``sample_rate_hz``; xdot from observed positions (``progress``: a bar)."""
    dt = 1.0 / sample_rate_hz
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    q = robot.sample_joints(rng, 1)[0]
    target = robot.sample_joints(rng, 1)[0]
    kappa = rng.uniform(*kappa_range_rad_s)
    theta, xdot, thetadot = [], [], []
    x = robot.fk(q)
    bar = tqdm(total=n, desc="babbling", unit="sample", disable=not progress, leave=False)
    while len(theta) < n:
        err = target - q
        dist = np.linalg.norm(err)
        if dist < target_tolerance_rad:
            target = robot.sample_joints(rng, 1)[0]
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
