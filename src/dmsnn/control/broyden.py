"""Broyden's rank-1 update of a Jacobian estimate from the moves a loop makes and sees: the one rule behind the
cable world's Broyden baseline (:class:`~dmsnn.worlds.cable.BroydenController`) and the limit slide's sensed
Jacobian (:class:`~dmsnn.control.limit_slide.LimitSlide`)."""

from __future__ import annotations

import numpy as np


def broyden_update(jacobian: np.ndarray, step: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """Broyden's rank-1 update of a Jacobian estimate (seen × step units) from one move: ``jacobian + (seen -
    jacobian step) stepᵀ / |step|²``, exact along ``step`` and unchanged across it. ``step`` must not be zero (the
    caller decides how small a move still measures the map)."""
    return jacobian + np.outer(seen - jacobian @ step, step) / float(step @ step)
