"""What the Numba backend needs of a neuron model: its tag, its four numbers per neuron, its v and u loops.

Every model shares the integration scheme of :mod:`dmsnn.engine.numba.integrate` (``substeps`` Euler sub-steps
of v, one step of u, then threshold and reset) and the reset (v <- the third number, u <- u + the fourth); what
differs is the two loops. A model's module in this package defines them as plain Python functions, which the
kernels compile, specialised by the type of the population's tag (:mod:`dmsnn.engine.numba.neurons`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from ....model.neurons import NeuronModel


@dataclass(frozen=True)
class NumbaNeuron:
    """How the Numba kernels integrate one neuron model (one per module of this package, as ``NEURON``).

    ``tag``: the one member of an ``IntEnum`` class of the model's own, which :class:`Topology` carries for each
    population. Numba types an enum member by its class, so the kernels compile for the model, and as a scalar,
    so it goes into the threads' parallel regions (a ``NamedTuple`` inside the topology does not). ``numbers``:
    the four per-neuron numbers the kernels take (rows 0-3 of ``Topology.params``): two the loops read (``p0``,
    ``p1``), then v after a spike and the jump of u at a spike. ``v_substep(tag, v, u, cur, p0, p1, peak, h,
    n)``: one forward-Euler sub-step of v of neurons ``0 .. n - 1`` (``peak``: each one's spike threshold, mV;
    ``h``: the sub-step, ms), leaving a neuron at threshold as it is. ``u_step(tag, u, v, p0, p1, dt, n)``: one
    step of u with the new v. The arrays are views from a range's first neuron, so that each loop runs from a
    constant 0 and vectorises (:mod:`dmsnn.engine.numba.integrate`). The loops keep the IEEE order of operations
    of the model's Brian2 statements (:mod:`dmsnn.engine.brian2.neurons`), so both backends give the same bits;
    their parameters are those above, annotated as the stubs' are (Numba matches an implementation to its stub
    by them)."""

    model: type[NeuronModel]
    tag: IntEnum
    numbers: Callable[[Any], tuple[float, float, float, float]]
    v_substep: Callable[..., None]
    u_step: Callable[..., None]
