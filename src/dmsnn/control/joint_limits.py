"""Joint ranges in the servo loops: a command is carried out as a robot controller does, stopping at the limit.

Every servo loop (kinematic, :func:`~.servo.servo_trial`; visual,
:func:`~.visual_servo.visual_servo_trial`) passes each period's joint-velocity command through
:func:`clip_to_ranges`. A joint inside its range that the command would take past a limit stops at
that limit; a joint already beyond a limit is not driven further out but may move back in (as
``dmsnn.hardware``'s guard does on the real arm). What the loop then applies, and what the
achieved task velocity ``J @ qdot_applied`` and an online learner see, is the clipped velocity.
Where no joint is clipped the applied command is the very array the controller gave (bit for bit).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import WorkspaceError


def clip_to_ranges(
    q: np.ndarray, qdot: np.ndarray, period_s: float, ranges_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One control period of ``qdot`` (rad/s) from ``q`` (rad) under the joint ranges ``[lo, hi]`` (rad).

    Returns ``(q_new, qdot_applied, hit)``: ``q_new = q + qdot_applied * period_s`` is ``q + qdot * period_s``
    clipped to ``[min(lo, q), max(hi, q)]`` per joint (a joint stops at its limit; one already beyond it keeps
    its angle or moves back in), ``qdot_applied`` is ``qdot`` where nothing was clipped and
    ``(q_new - q) / period_s`` where it was, and ``hit`` (bool per joint) marks the clipped joints.
    """
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    lo, hi = np.asarray(ranges_rad, dtype=float).T
    q_free = q + qdot * period_s
    q_new = np.clip(q_free, np.minimum(lo, q), np.maximum(hi, q))
    hit = q_new != q_free
    qdot_applied = np.where(hit, (q_new - q) / period_s, qdot) if hit.any() else qdot
    return q_new, qdot_applied, hit


def outside_ranges(
    q: np.ndarray, ranges_rad: np.ndarray, joint_numbers: Sequence[int] | None = None, tolerance_rad: float = 0.0
) -> list[str]:
    """One phrase per joint of ``q`` (rad) more than ``tolerance_rad`` outside its range, e.g. ``joint 2 at
    10.0 deg is outside [30, 120] deg``; empty when all are inside. ``joint_numbers``: how to name the joints
    (default 1, 2, ...)."""
    q = np.asarray(q, dtype=float)
    ranges = np.asarray(ranges_rad, dtype=float)
    numbers = list(joint_numbers) if joint_numbers is not None else list(range(1, len(q) + 1))
    return [
        f"joint {n} at {np.rad2deg(a):.1f} deg is outside [{np.rad2deg(lo):.4g}, {np.rad2deg(hi):.4g}] deg"
        for n, a, (lo, hi) in zip(numbers, q, ranges)
        if not lo - tolerance_rad <= a <= hi + tolerance_rad
    ]


def require_in_ranges(
    q: np.ndarray, ranges_rad: np.ndarray, what: str = "start posture", joint_numbers: Sequence[int] | None = None
) -> None:
    """WorkspaceError naming each joint of ``q`` (rad) outside its closed range (value and range in degrees)."""
    bad = outside_ranges(q, ranges_rad, joint_numbers)
    if bad:
        raise WorkspaceError(f"{what} outside the joint ranges: {'; '.join(bad)}")
