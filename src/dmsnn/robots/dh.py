"""Serial arms from a Denavit–Hartenberg table: forward kinematics and the positional Jacobian.

A table is data (``DHTable``): one row (a, d, alpha, theta offset) per revolute joint, in one of
the two conventions in use:

- ``standard`` (Denavit–Hartenberg; Universal Robots' tables): frame i = frame i-1 ·
  Rz(q_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i); joint i turns about z of frame i-1.
- ``modified`` (Craig; Franka Emika's tables): frame i = frame i-1 · Rx(alpha_i) Tx(a_i)
  Rz(q_i + offset_i) Tz(d_i), with row i holding Craig's a_{i-1}, alpha_{i-1}; joint i turns
  about z of frame i.

The arms dmsnn ships are named tables in ``dh_models.toml``, written from the makers' published
parameters. :class:`DHArm` is a :class:`~dmsnn.robots.base.Kinematics` over a table, with a
tool point given in the last frame (m) and joint ranges (deg).
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import numpy as np

from .base import JointRanges, check_joint_ranges

__all__ = ["CONVENTIONS", "DHArm", "DHTable", "dh_model", "dh_model_names"]

CONVENTIONS = ("standard", "modified")
MAX_JOINTS = 12
MAX_LENGTH_M = 10.0


def _row(name: str, values: Sequence[float], n: int | None) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a list of numbers; got {values!r}") from exc
    if arr.ndim != 1 or not 1 <= arr.size <= MAX_JOINTS or (n is not None and arr.size != n):
        want = f"{n}" if n is not None else f"1 to {MAX_JOINTS}"
        raise ValueError(f"{name} must be a flat list of {want} numbers (one per joint); got {values!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got {values!r}")
    return arr


@dataclass(frozen=True)
class DHTable:
    """One row per revolute joint: link length ``a_m`` and offset ``d_m`` (m), twist ``alpha_deg`` and joint-angle
    offset ``offset_deg`` (deg), in ``convention`` (``standard`` or ``modified``)."""

    convention: str
    a_m: tuple[float, ...]
    d_m: tuple[float, ...]
    alpha_deg: tuple[float, ...]
    offset_deg: tuple[float, ...]

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any], where: str = "robot.dh") -> DHTable:
        """Validate a table given as ``{convention, a_m, d_m, alpha_deg[, offset_deg]}`` (names ``where`` in
        errors)."""
        allowed = {"convention", "a_m", "d_m", "alpha_deg", "offset_deg"}
        if not isinstance(table, Mapping):
            raise ValueError(f"{where} must be a table with keys {sorted(allowed)}; got {table!r}")
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise ValueError(f"{where}.{unknown[0]} is not a DH table key; allowed: {sorted(allowed)}")
        missing = [k for k in ("convention", "a_m", "d_m", "alpha_deg") if k not in table]
        if missing:
            raise ValueError(f"{where}.{missing[0]} is required")
        if table["convention"] not in CONVENTIONS:
            raise ValueError(f"{where}.convention must be one of {list(CONVENTIONS)}; got {table['convention']!r}")
        a = _row(f"{where}.a_m", table["a_m"], None)
        n = a.size
        d = _row(f"{where}.d_m", table["d_m"], n)
        alpha = _row(f"{where}.alpha_deg", table["alpha_deg"], n)
        offset = _row(f"{where}.offset_deg", table.get("offset_deg", [0.0] * n), n)
        if np.any(np.abs(a) > MAX_LENGTH_M) or np.any(np.abs(d) > MAX_LENGTH_M):
            raise ValueError(f"{where}.a_m and d_m must be within ±{MAX_LENGTH_M:g} m")
        if np.any(np.abs(alpha) > 360) or np.any(np.abs(offset) > 360):
            raise ValueError(f"{where}.alpha_deg and offset_deg must be within ±360 deg")
        return cls(str(table["convention"]), *(tuple(map(float, v)) for v in (a, d, alpha, offset)))

    @property
    def n_joints(self) -> int:
        return len(self.a_m)


@cache
def _models() -> dict[str, dict[str, Any]]:
    text = resources.files("dmsnn.robots").joinpath("dh_models.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def dh_model_names() -> list[str]:
    """The named tables dmsnn ships (``robot.model``)."""
    return sorted(_models())


def dh_model(name: str) -> tuple[DHTable, dict[str, Any]]:
    """A shipped arm: its DH table and its other published data (``home_deg``, ``limits_deg``, ``source``)."""
    models = _models()
    if name not in models:
        raise ValueError(f"robot.model must be one of {dh_model_names()}; got {name!r}")
    entry = dict(models[name])
    keys = ("convention", "a_m", "d_m", "alpha_deg", "offset_deg")
    table = DHTable.from_mapping({k: entry.pop(k) for k in keys if k in entry}, f"dh model {name!r}")
    return table, entry


def _rot_z(c: float, s: float) -> np.ndarray:
    return np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _twist(a: float, alpha: float, d: float) -> np.ndarray:
    """Rx(alpha) with the translations a (along x) and d (along z) of a DH row, in the order the convention needs
    them composed by :meth:`DHArm.frames`."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


class DHArm(JointRanges):
    """A revolute serial arm from a :class:`DHTable`: ``fk(q)`` is the tool point (``tool_offset_m`` in the last
    frame) in the base frame, m; ``jacobian(q)`` its positional geometric Jacobian, m/rad.

    ``joint_ranges_deg``: one [lo, hi] per joint (default ±360°).
    """

    task_dim = 3

    def __init__(
        self,
        table: DHTable,
        joint_ranges_deg: Sequence[Sequence[float]] | None = None,
        tool_offset_m: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        self.table = table
        self.n_joints = table.n_joints
        ranges = [[-360.0, 360.0]] * self.n_joints if joint_ranges_deg is None else joint_ranges_deg
        self._ranges_deg, self._ranges_rad = check_joint_ranges(ranges, self.n_joints)
        tool = np.asarray(tool_offset_m, dtype=float)
        if tool.shape != (3,) or not np.all(np.isfinite(tool)) or np.any(np.abs(tool) > MAX_LENGTH_M):
            raise ValueError(
                f"tool_offset_m must be 3 finite numbers within ±{MAX_LENGTH_M:g} m; got {tool_offset_m!r}"
            )
        self.tool_offset_m = tool
        self._modified = table.convention == "modified"
        self._a = np.asarray(table.a_m)
        self._d = np.asarray(table.d_m)
        self._alpha = np.deg2rad(table.alpha_deg)
        self._offset = np.deg2rad(table.offset_deg)

    @property
    def workspace_reach_m(self) -> float:
        """An upper bound of the tool point's distance from the base origin: the sum of the rows' sqrt(a² + d²)
        and the tool offset's length (m)."""
        return float(np.hypot(self._a, self._d).sum() + np.linalg.norm(self.tool_offset_m))

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {self.n_joints} finite joint angles (rad); got {q!r}")
        return q

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Homogeneous transforms of frames 0..n in the base frame, shape (n+1, 4, 4)."""
        return self._frames_and_axes(q)[0]

    def _frames_and_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(frames 0..n, (n+1, 4, 4); for each joint the frame whose z axis and origin it turns about, (n, 4, 4))."""
        q = self._check_q(q) + self._offset
        out = np.empty((self.n_joints + 1, 4, 4))
        axes = np.empty((self.n_joints, 4, 4))
        out[0] = np.eye(4)
        for i in range(self.n_joints):
            turn = _rot_z(np.cos(q[i]), np.sin(q[i]))
            if self._modified:  # Rx(alpha) Tx(a), then Rz(q) Tz(d)
                axes[i] = out[i] @ _twist(self._a[i], self._alpha[i], 0.0)
                out[i + 1] = axes[i] @ turn @ _twist(0.0, 0.0, self._d[i])
            else:  # Rz(q) Tz(d) Tx(a) Rx(alpha); Tz(d) Tx(a) Rx(alpha) = Tz(d) · [Rx(alpha) with x-shift a]
                axes[i] = out[i]
                out[i + 1] = out[i] @ turn @ _twist(self._a[i], self._alpha[i], self._d[i])
        return out, axes

    def _tool(self, last: np.ndarray) -> np.ndarray:
        return last[:3, :3] @ self.tool_offset_m + last[:3, 3]

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self._tool(self.frames(q)[-1])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Positional geometric Jacobian of the tool point, (3, n_joints) m/rad: column i = z_i x (p - o_i)."""
        f, axes = self._frames_and_axes(q)
        p = self._tool(f[-1])
        return np.cross(axes[:, :3, 2], p - axes[:, :3, 3]).T

    def __repr__(self) -> str:
        return f"DHArm({self.table.convention}, {self.n_joints} joints, tool_offset_m={self.tool_offset_m.tolist()})"
