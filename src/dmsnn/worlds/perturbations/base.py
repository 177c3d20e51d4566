"""What every world wrapper shares: the trial runs in the wrapped world, which the wrapper has perturbed."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

from ...control.controllers import Controller
from ...control.protocol import Trials
from ...errors import ConfigError


class WorldWrapper:
    """A world changed after training, as Gymnasium's ``Wrapper`` changes an environment: each subclass is one
    perturbation, applied to the wrapped world when the wrapper is built (a simulated camera moved, an arm's link
    lengthened), so that targets drawn afterwards are drawn in the perturbed world too. Wrappers stack; attributes
    the wrapper does not define are the wrapped world's (``arm``, ``camera``, ``robot``, ...).

    ``name`` is the wrapper's key in a protocol file, ``fields`` its parameters."""

    name: ClassVar[str]
    fields: ClassVar[tuple[str, ...]]

    def __init__(self, world: Trials) -> None:
        self.world = world

    @classmethod
    def check(cls, params: Mapping[str, Any], cfg: Mapping[str, Any], where: str) -> None:
        """ConfigError naming ``where`` and the field unless ``params`` are this wrapper's, for a world of ``cfg``."""
        if set(params) != set(cls.fields):
            raise ConfigError(
                f"{where}: wrapper {cls.name!r} takes exactly the fields {list(cls.fields)}, got {sorted(params)}"
            )

    def trial(self, name: str, controller: Controller, task: Any, index: int) -> Any:
        return self.world.trial(name, controller, task, index)

    @property
    def unwrapped(self) -> Trials:
        """The innermost world."""
        world = self.world
        return world.unwrapped if isinstance(world, WorldWrapper) else world

    def __getattr__(self, attr: str) -> Any:
        if attr == "world":  # not yet set (a half-built wrapper): no recursion
            raise AttributeError(attr)
        return getattr(self.world, attr)


def finite_number(value: Any, where: str, lo: float, hi: float) -> float:
    """``value`` as a float in [lo, hi]; ConfigError naming ``where`` and the range otherwise."""
    ok = not isinstance(value, bool) and isinstance(value, int | float) and lo <= value <= hi  # no float(): 10**400
    if not ok or not math.isfinite(value):
        raise ConfigError(f"{where} must be a finite number in [{lo:g}, {hi:g}], got {value!r}")
    return float(value)


def point(value: Any, where: str, bound: float) -> tuple[float, float, float]:
    """``value`` as 3 finite coordinates within +-``bound``; ConfigError naming ``where`` otherwise."""
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ConfigError(f"{where} must be 3 numbers (x, y, z in m), got {value!r}")
    x, y, z = (finite_number(v, where, -bound, bound) for v in value)
    return x, y, z
