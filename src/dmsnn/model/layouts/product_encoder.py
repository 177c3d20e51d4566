"""One sample's currents of a group of bundles, the numbers :meth:`NetworkSpec.input_currents` (or
``teacher_currents``) gives, bit for bit, in fewer NumPy calls: the conjunctive layout's control-time encoder, and
every layout's encoder of online learning's samples (:meth:`Layout.training_encoder`).

Each (code, value columns) pair is encoded once, with the shapes ``Bundle.encode_batch`` gives it (a direction
code shared by every posture bundle is computed once, not once per bundle); each bundle's activation is the
product of its codes' in their order (``encode_batch`` starts from 1.0 x the first, the same number; a bundle of
one code is that code's activation); peaks and the floor are applied to the whole group at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..network import Bundle, NetworkSpec, floored


class ProductEncoder:
    """``(scalars (n_scalars,), velocity (dim,) or None)`` -> currents of ``bundles``, concatenated in their order.

    ``columns``: for each bundle, the columns of ``concatenate([scalars, velocity])`` its values are, in order
    (what the layout's ``input_values`` selects); ``current``: the peak, a multiple of each bundle's I*; ``floor``:
    an activation below it gives 0 (:func:`~dmsnn.model.network.floored`)."""

    def __init__(
        self, bundles: tuple[Bundle, ...], columns: dict[str, np.ndarray], current: float, floor: float = 0.0
    ) -> None:
        self._codes: dict[tuple[Any, tuple[int, ...]], tuple[Any, np.ndarray]] = {}
        self._plan: list[list[tuple[Any, tuple[int, ...]]]] = []
        for bundle in bundles:
            cols = [int(c) for c in columns[bundle.name]]
            if len(cols) != bundle.n_values:
                raise ValueError(f"bundle {bundle.name!r} reads {bundle.n_values} values, got {len(cols)} columns")
            keys, start = [], 0
            for code in bundle.codes:
                key = (code, tuple(cols[start : start + code.n_values]))
                self._codes.setdefault(key, (code, np.array(key[1])))
                keys.append(key)
                start += code.n_values
            self._plan.append(keys)
        peaks = [current * b.neuron.bifurcation_current for b in bundles]
        self._peak = np.repeat(peaks, [b.size for b in bundles])
        self._floor = floor

    @classmethod
    def inputs(cls, spec: NetworkSpec, columns: dict[str, np.ndarray]) -> ProductEncoder:
        """The input layer's currents: :meth:`NetworkSpec.input_currents` of one sample."""
        return cls(spec.inputs, columns, spec.drive.input_current, spec.drive.input_floor)

    def __call__(self, scalars: np.ndarray, velocity: np.ndarray | None) -> np.ndarray:
        values = np.concatenate([scalars, velocity]) if velocity is not None else np.asarray(scalars, dtype=float)
        acts = {}
        for key, (code, cols) in self._codes.items():  # (1,) or (1, n_values), as encode_batch passes one sample
            part = values[cols] if code.n_values == 1 else values[cols][None, :]
            acts[key] = code.encode(part)[0]
        per_bundle = []
        for keys in self._plan:
            act = acts[keys[0]]
            for key in keys[1:]:
                act = (act[:, None] * acts[key][None, :]).ravel()
            per_bundle.append(act)
        act = np.concatenate(per_bundle)
        return floored(self._peak * act, act, self._floor)
