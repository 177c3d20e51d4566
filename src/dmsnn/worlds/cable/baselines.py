"""Baseline shape-servo controllers (Controller protocol: q = gripper pose, v = desired feature velocity).

- :class:`FdJacobianController`: the oracle, a finite-difference Jacobian of the features at every step (the
  plant's state is saved and restored around the probes: no real system can do this).
- :class:`BroydenController`: a Jacobian estimated from three exploratory moves, then updated by Broyden's rule from
  each observed move, as model-free shape servoing does (Navarro-Alarcon & Liu 2018).
- :class:`LinearMapController`: one constant map from feature velocity to pose velocity, least squares over
  babbling; what a learnt map without state dependence can do at best.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ...control.broyden import broyden_update
from ...errors import ConfigError
from .plant import CablePlant
from .sensor import Sensor
from .shape_servo import Babble

FD_DELTA = (0.001, 0.001, math.radians(1.0))  # the oracle's probe moves: m, m, rad
EXPLORE_DELTA = (0.002, 0.002, math.radians(2.0))  # Broyden's exploratory moves: m, m, rad


def _delta_within(plant: CablePlant, pose: np.ndarray, axis: int, delta: float) -> float:
    """``delta`` along ``axis``, or its opposite if that leaves the gripper box."""
    return delta if pose[axis] + delta <= plant.hi[axis] else -delta


def fd_jacobian(plant: CablePlant, sensor: Sensor, delta: tuple[float, float, float] = FD_DELTA) -> np.ndarray:
    """The features' Jacobian (d, 3) at the plant's state by one-sided differences, the state restored after each
    probe: feature units per m, m, rad."""
    state = plant.snapshot()
    pose = plant.pose
    s0 = sensor.read().features
    jac = np.empty((s0.size, 3))
    for axis in range(3):
        h = _delta_within(plant, pose, axis, delta[axis])
        dr = np.zeros(3)
        dr[axis] = h
        plant.command(dr)
        jac[:, axis] = (sensor.read().features - s0) / h
        plant.restore(state)
    return jac


class FdJacobianController:
    """qdot = J^+ v with J by finite differences at every step (``jacobian()``, at the plant's current state)."""

    name = "fd-jacobian"

    def __init__(self, jacobian: Callable[[], np.ndarray], rcond: float = 1e-6) -> None:
        self.jacobian, self.rcond = jacobian, rcond

    def reset(self, q: np.ndarray) -> None:
        pass

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        return np.linalg.pinv(self.jacobian(), rcond=self.rcond) @ np.asarray(v_desired, dtype=float)


class BroydenController:
    """qdot = Q^+ v with Q from exploratory moves at ``reset`` and Broyden's update at every ``observe``:
    Q <- Q + (ds - Q dr) dr^T / (dr^T dr), skipped for moves shorter than ``min_move``.

    ``probe(pose) -> features`` moves the plant to ``pose`` and reads its features: the exploration moves the real
    cable (``exploration_moves`` counts them) and ends back at the start pose."""

    name = "broyden"

    def __init__(
        self,
        probe: Callable[[np.ndarray], np.ndarray],
        lo: np.ndarray,
        hi: np.ndarray,
        delta: tuple[float, float, float] = EXPLORE_DELTA,
        rcond: float = 1e-6,
        min_move: float = 1e-6,
    ) -> None:
        self.probe, self.lo, self.hi = probe, np.asarray(lo, float), np.asarray(hi, float)
        self.delta, self.rcond, self.min_move = np.asarray(delta, float), rcond, min_move
        self.jacobian: np.ndarray | None = None
        self.exploration_moves = 0
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self, q: np.ndarray) -> None:
        """Three exploratory moves from ``q`` (one per axis, away from the box's edge), each followed by a move
        back, give the first estimate."""
        q = np.asarray(q, dtype=float)
        s0 = self.probe(q)
        columns = []
        for axis in range(3):
            h = self.delta[axis] if q[axis] + self.delta[axis] <= self.hi[axis] else -self.delta[axis]
            moved = q.copy()
            moved[axis] += h
            columns.append((self.probe(moved) - s0) / h)
            s0 = self.probe(q)
        self.exploration_moves += 6
        self.jacobian = np.column_stack(columns)
        self._last = None

    def observe(self, q: np.ndarray, features: np.ndarray, time_s: float) -> None:
        """Broyden's update from the move that ends at pose ``q`` (m, m, rad) with ``features`` (the Learner
        protocol; ``time_s`` is not needed: the update uses the move, not its speed)."""
        q, s = np.asarray(q, dtype=float), np.asarray(features, dtype=float)
        if self._last is not None and self.jacobian is not None:
            dr, ds = q - self._last[0], s - self._last[1]
            if float(dr @ dr) > self.min_move**2:
                self.jacobian = broyden_update(self.jacobian, dr, ds)
        self._last = (q, s)

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        if self.jacobian is None:
            raise ConfigError("broyden: command before reset (the Jacobian is not estimated yet)")
        return np.linalg.pinv(self.jacobian, rcond=self.rcond) @ np.asarray(v_desired, dtype=float)


class LinearMapController:
    """qdot = A v with the one A (3, d) that best maps feature changes to pose changes over babbling."""

    name = "linear"

    def __init__(self, matrix: np.ndarray) -> None:
        self.matrix = np.asarray(matrix, dtype=float)

    @classmethod
    def fit(cls, data: Babble) -> LinearMapController:
        """Least squares of dpose on dfeatures over ``data``."""
        solution, *_ = np.linalg.lstsq(data.dfeatures, data.dpose, rcond=None)
        return cls(solution.T)

    def reset(self, q: np.ndarray) -> None:
        pass

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        return self.matrix @ np.asarray(v_desired, dtype=float)


def plant_probe(plant: CablePlant, sensor: Sensor) -> Callable[[np.ndarray], np.ndarray]:
    """``probe(pose)``: move ``plant`` to ``pose`` and read ``sensor``'s features (for :class:`BroydenController`)."""

    def probe(pose: np.ndarray) -> np.ndarray:
        plant.move_to(pose)
        return sensor.read().features

    return probe
