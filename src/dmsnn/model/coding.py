"""Population codes: Gaussian tuning over a value (paper eq. 4) with central-neuron voting
decoding (eq. 5), and a direction code over unit vectors (conjunctive layout)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class PopulationCode:
    """A 1-D population code: ``size`` neurons with centres evenly spread over [lo, hi].

    The tuning width is ``sigma = width_steps * (hi - lo) / (size - 1)`` (value units),
    i.e. a fixed number of grid steps; the paper only says sigma follows from N and the
    range, so the number of steps is a documented parameter (``network.tuning_width_steps``).
    """

    lo: float
    hi: float
    size: int
    width_steps: float = 1.5
    n_values = 1  # columns of a sample this code reads

    def __post_init__(self) -> None:
        if not (np.isfinite(self.lo) and np.isfinite(self.hi) and self.hi > self.lo):
            raise ValueError(f"code range must be finite with hi > lo, got [{self.lo}, {self.hi}]")
        if self.size < 2:
            raise ValueError(f"code size must be >= 2, got {self.size}")
        if not self.width_steps > 0:
            raise ValueError(f"width_steps must be > 0, got {self.width_steps}")

    @property
    def centers(self) -> np.ndarray:
        """Preferred values psi_c of the neurons, shape (size,), read-only (computed once per code)."""
        return _even_centres(self.lo, self.hi, self.size)

    @property
    def sigma(self) -> float:
        """Tuning-curve standard deviation in value units."""
        return self.width_steps * (self.hi - self.lo) / (self.size - 1)

    def encode(self, value: float | np.ndarray) -> np.ndarray:
        """Activation alpha_i in [0, 1] of each neuron; values are clipped to [lo, hi].

        A scalar gives shape (size,); an array of shape (k,) gives (k, size).
        """
        x = np.clip(np.asarray(value, dtype=float), self.lo, self.hi)
        return np.exp(-((x[..., None] - self.centers) ** 2) / (2.0 * self.sigma**2))

    def decode(self, activity: np.ndarray) -> float:
        """Central-neuron voting: sum(psi_i a_i) / sum(a_i); NaN when the bundle is silent."""
        act = np.asarray(activity, dtype=float)
        total = act.sum()
        if total <= 0:
            return float("nan")
        return float(act @ self.centers / total)


@dataclass(frozen=True)
class DirectionCode:
    """A code over the direction of a vector in R^dim: ``size`` preferred unit vectors.

    Activation alpha = exp((u . c - 1) / sigma^2) for the unit vector u of the value, which is
    exp(-delta^2 / (2 sigma^2)) to second order in the angle delta between u and centre c: a
    Gaussian in angle, as the scalar code is in value. Centres: evenly spaced on the circle
    (dim 2), a Fibonacci lattice on the sphere (dim 3), +-1 (dim 1). ``sigma`` (rad) is
    ``width_steps`` times the mean angular spacing of the centres. The speed is not coded: a
    zero vector activates every neuron at exp(-1/sigma^2).
    """

    dim: int
    size: int
    width_steps: float = 0.75

    def __post_init__(self) -> None:
        if self.dim not in (1, 2, 3):
            raise ValueError(f"a direction code needs dimension 1, 2 or 3, got {self.dim}")
        if self.size < (2 if self.dim == 1 else 3) or (self.dim == 1 and self.size != 2):
            raise ValueError(f"direction code size must be 2 for dim 1 and >= 3 otherwise, got {self.size}")
        if not self.width_steps > 0:
            raise ValueError(f"width_steps must be > 0, got {self.width_steps}")

    @property
    def n_values(self) -> int:
        return self.dim

    @property
    def centers(self) -> np.ndarray:
        """Preferred unit vectors, shape (size, dim), read-only (computed once per code: the encoder runs every
        control period)."""
        return _direction_centres(self.dim, self.size)

    @property
    def spacing_rad(self) -> float:
        """Mean angle between neighbouring centres."""
        if self.dim == 1:
            return np.pi
        if self.dim == 2:
            return 2 * np.pi / self.size
        return float(np.sqrt(4 * np.pi / self.size))

    @property
    def sigma(self) -> float:
        """Angular tuning width (rad)."""
        return self.width_steps * self.spacing_rad

    def encode(self, value: np.ndarray) -> np.ndarray:
        """Activations for vectors ``value`` of shape (dim,) or (k, dim); returns (size,) or (k, size)."""
        x = np.asarray(value, dtype=float)
        norm = np.linalg.norm(x, axis=-1, keepdims=True)
        unit = np.divide(x, norm, out=np.zeros_like(x), where=norm > 0)
        return np.exp((unit @ self.centers.T - 1.0) / self.sigma**2)


@lru_cache(maxsize=256)
def _even_centres(lo: float, hi: float, size: int) -> np.ndarray:
    """:attr:`PopulationCode.centers`: ``size`` values evenly spaced over [lo, hi], read-only."""
    out = np.linspace(lo, hi, size)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _direction_centres(dim: int, size: int) -> np.ndarray:
    """:attr:`DirectionCode.centers`: +-1 (dim 1), evenly spaced on the circle (dim 2), a Fibonacci lattice on the
    sphere (dim 3); read-only."""
    if dim == 1:
        out = np.array([[-1.0], [1.0]])
    elif dim == 2:
        phi = 2 * np.pi * np.arange(size) / size
        out = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    else:
        k = np.arange(size)
        z = 1.0 - (2 * k + 1) / size
        r = np.sqrt(1.0 - z**2)
        phi = np.pi * (3.0 - np.sqrt(5.0)) * k
        out = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=16)
def box_centres(extent: tuple[float, ...], size: int, iterations: int = 30, seed: int = 0) -> np.ndarray:
    """``size`` points spread evenly over the box [0, extent_1] x ... x [0, extent_d]: a centroidal Voronoi
    tessellation (Lloyd's k-means on a fixed uniform sample of ``40 * size`` points, seeded), shape (size, d),
    read-only.

    Evenly spread means every point of the box has a centre near it, whatever the dimension, which a product grid
    achieves only with grid^d centres; an axis of small extent gets few centres along it. Deterministic for given
    arguments (cached).
    """
    rng = np.random.default_rng(seed)
    pts = rng.random((min(40 * size, 400_000), len(extent))) * np.asarray(extent, dtype=float)
    centres = pts[rng.choice(len(pts), size, replace=False)].copy()
    for _ in range(iterations):
        nearest = cKDTree(centres).query(pts)[1]
        counts = np.bincount(nearest, minlength=size)
        sums = np.stack([np.bincount(nearest, weights=pts[:, k], minlength=size) for k in range(len(extent))], axis=1)
        moved = counts > 0
        centres[moved] = sums[moved] / counts[moved, None]
    centres.setflags(write=False)
    return centres


@dataclass(frozen=True)
class CentresCode:
    """A code over a box of ``len(lo)`` variables by ``size`` centres spread evenly over it (:func:`box_centres`).

    Variable k is scaled to [0, scales_k] over its [lo_k, hi_k] (scales: how much the variable matters, 1 by
    default; 0 drops it); a neuron's activation is the Gaussian of the scaled distance to its centre, with
    ``sigma = width * spacing`` and ``spacing`` the mean distance from a centre to its nearest neighbour. The
    centres are spread over the box widened by ``margin`` of each side's length at both ends (values are still
    clipped to the box itself), so that a value on the box's face has centres on both sides of it. The posture
    code of the conjunctive layout for arms with many joints: its size is chosen, not ``grid ** joints``
    (docs/layouts.md).
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    size: int
    width: float = 1.0
    scales: tuple[float, ...] | None = None
    margin: float = 0.0

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.lo, dtype=float), np.asarray(self.hi, dtype=float)
        if lo.shape != hi.shape or lo.ndim != 1 or lo.size < 1 or not np.all(np.isfinite(lo) & np.isfinite(hi)):
            raise ValueError(f"a centres code needs finite lo and hi of one length, got {self.lo}, {self.hi}")
        if not np.all(hi > lo):
            raise ValueError(f"a centres code needs hi > lo on every axis, got {self.lo}, {self.hi}")
        if self.size < 2:
            raise ValueError(f"centres code size must be >= 2, got {self.size}")
        if not self.width > 0:
            raise ValueError(f"centres width must be > 0, got {self.width}")
        sc = self.extent
        if len(sc) != lo.size or not all(np.isfinite(v) and 0 <= v <= 1 for v in sc) or max(sc) <= 0:
            raise ValueError(f"centres scales must be {lo.size} numbers in [0, 1], not all 0, got {self.scales}")
        if not (np.isfinite(self.margin) and 0 <= self.margin <= 1):
            raise ValueError(f"centres margin must be in [0, 1], got {self.margin}")

    @property
    def n_values(self) -> int:
        return len(self.lo)

    @property
    def extent(self) -> tuple[float, ...]:
        """The scaled box's side along each variable."""
        return (1.0,) * len(self.lo) if self.scales is None else tuple(float(v) for v in self.scales)

    @property
    def unit_centers(self) -> np.ndarray:
        """Centres in the scaled box (widened by ``margin``), shape (size, n_values)."""
        return _widened_centres(self.extent, self.size, self.margin)

    @property
    def centers(self) -> np.ndarray:
        """Centres in value units, shape (size, n_values) (an axis of scale 0 sits at its lo)."""
        lo, hi, ext = np.asarray(self.lo), np.asarray(self.hi), np.asarray(self.extent)
        unit = np.divide(self.unit_centers, ext, out=np.zeros_like(self.unit_centers), where=ext > 0)
        return lo + unit * (hi - lo)

    @property
    def spacing(self) -> float:
        """Mean distance (scaled box) from a centre to its nearest neighbour."""
        return _nearest_spacing(self.extent, self.size, self.margin)

    @property
    def sigma(self) -> float:
        """Tuning width in scaled-box distance."""
        return self.width * self.spacing

    def encode(self, value: np.ndarray) -> np.ndarray:
        """Activations for values of shape (n_values,) or (k, n_values), clipped to the box; (size,) or (k, size)."""
        x = np.asarray(value, dtype=float)
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        z = np.clip((x - lo) / (hi - lo), 0.0, 1.0) * np.asarray(self.extent)
        d2 = ((z[..., None, :] - self.unit_centers) ** 2).sum(axis=-1)
        return np.exp(-d2 / (2.0 * self.sigma**2))


@lru_cache(maxsize=16)
def _widened_centres(extent: tuple[float, ...], size: int, margin: float) -> np.ndarray:
    """:func:`box_centres` over [-margin * e, (1 + margin) * e] on each axis of extent e (read-only)."""
    if margin == 0:
        return box_centres(extent, size)
    ext = np.asarray(extent, dtype=float)
    centres = box_centres(tuple(float(e) for e in ext * (1 + 2 * margin)), size) - margin * ext
    centres.setflags(write=False)
    return centres


@lru_cache(maxsize=16)
def _nearest_spacing(extent: tuple[float, ...], size: int, margin: float) -> float:
    c = _widened_centres(extent, size, margin)
    return float(cKDTree(c).query(c, k=2)[0][:, 1].mean())
