"""The servo's speed-limited proportional law, shared by the planar and the visual servo loop, and the optional
pull back to the straight line."""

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


def line_pull(position: np.ndarray, start: np.ndarray, goal: np.ndarray, gain_per_s: float) -> np.ndarray:
    """Velocity back toward the straight segment start -> goal: gain * (p - x), p the point of the segment nearest
    the position x (m/s; m in, 1/s gain). Zero on the segment. A path-following term: the paper's law heads for
    the goal from wherever the arm is, so a deviation (a joint held at its range, an error of the map) stays in
    the path; this term removes it at the rate ``gain_per_s``."""
    x, a, b = (np.asarray(z, dtype=float) for z in (position, start, goal))
    d = b - a
    length_sq = float(d @ d)
    s = 0.0 if length_sq == 0.0 else min(max(float((x - a) @ d) / length_sq, 0.0), 1.0)
    return gain_per_s * (a + s * d - x)


class ShortfallIntegral:
    """The integral of what the sensed task velocity fell short of the command: gain * sum (v_d - v_sensed) T
    (m/s), added to the next command, its norm held to ``cap`` (m/s: no wind-up where the arm cannot move).

    A joint held at its range takes its share of every command with it; the map does not know, and near the
    target, where commands are small, the free joints' share can be too small to finish. The integral raises the
    command until the sensed velocity is the one asked for."""

    def __init__(self, gain_per_s: float, cap_m_s: float, dim: int) -> None:
        self.gain_per_s, self.cap_m_s = gain_per_s, cap_m_s
        self.correction = np.zeros(dim)

    def add(self, commanded: np.ndarray, sensed: np.ndarray, period_s: float) -> None:
        """One period: the command v_d + correction that was sent and the velocity sensed over that period (m/s)."""
        z = self.correction + self.gain_per_s * period_s * (commanded - self.correction - sensed)
        norm = float(np.linalg.norm(z))
        self.correction = z if norm <= self.cap_m_s else z * (self.cap_m_s / norm)
