"""How the kernels cut a stage into parts, one per thread, and put the parts' spikes back together in order.

A part owns whole neurons, columns or presynaptic inputs and does their operations in the order one loop would,
so the results are the same bits whatever the count (:mod:`dmsnn.engine.numba`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def part_count(threads: int | None) -> int:
    """How many parts a stage runs in: ``threads``, or 1 for None."""
    if threads is None:
        return 1
    return threads


@njit(cache=True)
def even_parts(n: int, parts: int) -> np.ndarray:
    """Bounds of ``min(parts, n)`` (at least 1) contiguous parts of ``range(n)``, as even as they can be."""
    p = max(min(parts, n), 1)
    bounds = np.empty(p + 1, dtype=np.int64)
    for c in range(p + 1):
        bounds[c] = c * n // p
    return bounds


@njit(cache=True)
def bundle_groups(out_lo: np.ndarray, n_out: int, parts: int) -> np.ndarray:
    """Bounds of at most ``parts`` contiguous groups of whole output bundles (``out_lo``: :class:`Topology`), each
    cut at the first bundle start at or after an even share of the outputs."""
    bounds = np.empty(max(parts, 1) + 1, dtype=np.int64)
    bounds[0] = 0
    g = 1
    for j in range(1, n_out):
        if g < parts and out_lo[j] == j and j * parts >= g * n_out:  # j starts a bundle past share g
            bounds[g] = j
            g += 1
    bounds[g] = n_out
    return bounds[: g + 1]


@njit(cache=True, inline="always")
def merge_step(
    t: int, parts_spk: np.ndarray, bounds: np.ndarray, counts: np.ndarray, spk_t: np.ndarray, spk_i: np.ndarray, ns: int
) -> int:
    """Append step ``t``'s spikes of each part (``bounds``, ``counts``: as :func:`_run_active` keeps them) to the
    raster, parts in order; returns the new count."""
    n_steps = counts.shape[1] - 1
    for c in range(counts.shape[0]):
        at = bounds[c] * n_steps
        for s in range(counts[c, t], counts[c, t + 1]):
            spk_t[ns] = t
            spk_i[ns] = parts_spk[at + s]
            ns += 1
    return ns
