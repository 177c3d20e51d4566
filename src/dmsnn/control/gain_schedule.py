"""The servo's speed-limited proportional law, shared by the planar and the visual servo loop."""

from __future__ import annotations

import numpy as np


def approach_velocity(error: np.ndarray, max_speed_m_s: float, gain_per_s: float) -> np.ndarray:
    """Desired velocity toward a goal: v_d = min(max_speed, gain * ||e||) * e / ||e|| (m/s).

    Constant speed far from the goal, exponential approach (v_d = gain * e) near it; zero
    at the goal. ``error`` is goal minus position (m).
    """
    e = np.asarray(error, dtype=float)
    dist = float(np.linalg.norm(e))
    if dist == 0.0:
        return np.zeros_like(e)
    return min(max_speed_m_s, gain_per_s * dist) * e / dist
