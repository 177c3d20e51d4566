"""Pure safety functions applied to every joint-velocity command before it reaches a real arm.

Order in :func:`safe_velocity`: first the range guard (zero what would push a joint further out of its
range), then the speed clamp (one factor for the whole vector). Guarding first means a zeroed joint
does not make the clamp scale the other joints down.
"""

from __future__ import annotations

import math

import numpy as np

# UR3 joint speed limits (Universal Robots data sheet): base, shoulder, elbow 180 deg/s; wrists 360 deg/s.
# One ceiling for every joint, the lowest of them.
MAX_JOINT_SPEED_RAD_S = math.pi


def clamp_speed(qdot: np.ndarray, limit_rad_s: float) -> np.ndarray:
    """Scale ``qdot`` (rad/s) by one factor so that max |qdot_i| <= ``limit_rad_s``; a slower command is unchanged.

    One factor for the whole vector keeps the direction of motion in joint space (clamping each joint on
    its own would bend the path). The final clip only removes the rounding of that product (at most one
    ulp of the limit).
    """
    qdot = np.asarray(qdot, dtype=float)
    peak = float(np.max(np.abs(qdot), initial=0.0))
    if peak <= limit_rad_s:
        return qdot.copy()
    return np.clip(qdot * (limit_rad_s / peak), -limit_rad_s, limit_rad_s)


def guard_ranges(q: np.ndarray, qdot: np.ndarray, ranges_rad: np.ndarray) -> np.ndarray:
    """Zero each ``qdot_i`` (rad/s) that would drive joint i, at or beyond its [lo, hi] (rad), further out.

    A joint at or above ``hi`` may only move down, at or below ``lo`` only up; joints inside their
    range, and every inward component, pass unchanged.
    """
    q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
    lo, hi = np.asarray(ranges_rad, dtype=float).T
    outward = ((q >= hi) & (qdot > 0.0)) | ((q <= lo) & (qdot < 0.0))
    return np.where(outward, 0.0, qdot)


def safe_velocity(q: np.ndarray, qdot: np.ndarray, ranges_rad: np.ndarray, limit_rad_s: float) -> np.ndarray:
    """The command that is sent: :func:`guard_ranges`, then :func:`clamp_speed`."""
    return clamp_speed(guard_ranges(q, qdot, ranges_rad), limit_rad_s)
