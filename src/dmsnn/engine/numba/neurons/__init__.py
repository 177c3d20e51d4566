"""The Numba backend's neuron models: a registry from a model class to how the kernels integrate it.

Each module of this package but ``base`` defines one model's :class:`~.base.NumbaNeuron` as ``NEURON``; they are
found here, so a new model's loops are one module beside ``izhikevich.py`` and ``lif.py``. The kernels call the
stubs below (:func:`v_substep`, :func:`u_step`) with a population's tag; Numba's ``overload`` picks the tag's
model's loop when it compiles them, so each pair of input and output models gets kernels of its
own, with no test of the model at run time (nengo's ``Builder.register``, done by types).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from enum import IntEnum
from importlib import import_module
from pkgutil import iter_modules

import numpy as np
from numba import njit
from numba.core import types
from numba.core.dispatcher import Dispatcher
from numba.core.errors import NumbaIRAssumptionWarning
from numba.extending import overload

from ....model.neurons import NeuronModel
from .base import NumbaNeuron

# Inlining a loop from an overload, Numba's SSA check warns, once per compile, that the loop's phi variables are not
# in scope (NumbaIRAssumptionWarning, "an internal pedantic check"). The kernels still give the dense loop's and
# Brian2's spikes and weights, bit for bit (tests/test_settled_inputs.py, tests/test_crosscheck.py): only these
# warnings, of these two loops, are silenced.
warnings.filterwarnings(
    "ignore", r"variable '_(v_substep|u_step)__locals__impl_[\w.]+' is not in scope", NumbaIRAssumptionWarning
)
NUMBA_NEURONS: dict[type[NeuronModel], NumbaNeuron] = {
    n.model: n
    for n in (import_module(f"{__name__}.{m.name}").NEURON for m in iter_modules(__path__) if m.name != "base")
}
# per tag class: the model's two loops compiled to be inlined where they are called (a call per sub-step, with its
# seven arrays, made the settled path twice as slow)
_LOOPS = {
    type(n.tag): (njit(inline="always")(n.v_substep), njit(inline="always")(n.u_step)) for n in NUMBA_NEURONS.values()
}


def numba_neuron(model: type[NeuronModel]) -> NumbaNeuron:
    """The Numba backend's build of neuron model ``model`` (ValueError naming it if there is none)."""
    if model not in NUMBA_NEURONS:
        have = ", ".join(m.model for m in NUMBA_NEURONS)
        raise ValueError(f"the numba backend has no kernels for neuron model {model.model!r} (it has {have})")
    return NUMBA_NEURONS[model]


def _loops(tag: types.Type) -> tuple[Dispatcher, Dispatcher] | None:
    """The v and u loops of the model whose tag has the Numba type ``tag``, or None (no implementation: Numba
    names the call)."""
    return _LOOPS.get(tag.instance_class) if isinstance(tag, types.EnumMember) else None


def v_substep(
    tag: IntEnum,
    v: np.ndarray,
    u: np.ndarray,
    cur: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    peak: np.ndarray,
    h: float,
    n: int,
) -> None:
    """One sub-step of v of the model ``tag`` stands for (:class:`~.base.NumbaNeuron`); compiled code only."""
    raise NotImplementedError("v_substep runs inside the Numba kernels")


def u_step(tag: IntEnum, u: np.ndarray, v: np.ndarray, p0: np.ndarray, p1: np.ndarray, dt: float, n: int) -> None:
    """One step of u of the model ``tag`` stands for (:class:`~.base.NumbaNeuron`); compiled code only."""
    raise NotImplementedError("u_step runs inside the Numba kernels")


def one_model(a: IntEnum, b: IntEnum) -> bool:
    """Whether tags ``a`` and ``b`` stand for the same model: a constant of the compiled code."""
    raise NotImplementedError("one_model runs inside the Numba kernels")


# The typing functions below take the stubs' parameters, annotations included: Numba matches each implementation's
# signature to theirs. They receive Numba types, and return the call of the tag's model's loop (inlined there),
# or None: no implementation.


@overload(v_substep, inline="always")
def _v_substep(
    tag: IntEnum,
    v: np.ndarray,
    u: np.ndarray,
    cur: np.ndarray,
    p0: np.ndarray,
    p1: np.ndarray,
    peak: np.ndarray,
    h: float,
    n: int,
) -> Callable[..., None] | None:
    loops = _loops(tag)
    if loops is None:
        return None
    loop = loops[0]

    def impl(
        tag: IntEnum,
        v: np.ndarray,
        u: np.ndarray,
        cur: np.ndarray,
        p0: np.ndarray,
        p1: np.ndarray,
        peak: np.ndarray,
        h: float,
        n: int,
    ) -> None:
        loop(tag, v, u, cur, p0, p1, peak, h, n)

    return impl


@overload(u_step, inline="always")
def _u_step(
    tag: IntEnum, u: np.ndarray, v: np.ndarray, p0: np.ndarray, p1: np.ndarray, dt: float, n: int
) -> Callable[..., None] | None:
    loops = _loops(tag)
    if loops is None:
        return None
    loop = loops[1]

    def impl(tag: IntEnum, u: np.ndarray, v: np.ndarray, p0: np.ndarray, p1: np.ndarray, dt: float, n: int) -> None:
        loop(tag, u, v, p0, p1, dt, n)

    return impl


@overload(one_model)
def _one_model(a: IntEnum, b: IntEnum) -> Callable[[IntEnum, IntEnum], bool]:
    same = a == b

    def impl(a: IntEnum, b: IntEnum) -> bool:
        return same

    return impl


__all__ = ["NUMBA_NEURONS", "NumbaNeuron", "numba_neuron", "one_model", "u_step", "v_substep"]
