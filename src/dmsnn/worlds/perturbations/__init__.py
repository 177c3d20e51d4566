"""World wrappers: perturbations of a world after training, one module each (as Gymnasium's wrappers are).

A perturbation is written in a protocol file as a table, ``{ wrapper = "camera_roll", roll_deg = 30 }``;
:func:`check_perturbation` validates one against the config of the world it will perturb (before any training),
:func:`perturb` wraps a world in a list of them, in order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ...control.protocol import Trials
from ...errors import ConfigError
from .base import WorldWrapper
from .camera_move import CameraMove
from .camera_roll import CameraRoll
from .longer_tool import LongerTool
from .sensor_latency import SensorLatency

WRAPPERS: dict[str, type[WorldWrapper]] = {w.name: w for w in (CameraRoll, CameraMove, LongerTool, SensorLatency)}


def check_perturbation(spec: Any, cfg: Mapping[str, Any], where: str) -> None:
    """ConfigError naming ``where`` and the field unless ``spec`` is a wrapper table for a world of ``cfg``."""
    if not isinstance(spec, Mapping) or spec.get("wrapper") not in WRAPPERS:
        got = spec.get("wrapper") if isinstance(spec, Mapping) else spec
        raise ConfigError(f"{where}: a perturbation is a table with wrapper = one of {sorted(WRAPPERS)}, got {got!r}")
    params = {k: v for k, v in spec.items() if k != "wrapper"}
    WRAPPERS[spec["wrapper"]].check(params, cfg, where)


def perturb(world: Trials, specs: Sequence[Mapping[str, Any]]) -> Trials:
    """``world`` wrapped in each perturbation of ``specs``, in order (the first innermost)."""
    for spec in specs:
        params = {k: v for k, v in spec.items() if k != "wrapper"}
        world = WRAPPERS[spec["wrapper"]](world, **params)
    return world


__all__ = [
    "WRAPPERS",
    "CameraMove",
    "CameraRoll",
    "LongerTool",
    "SensorLatency",
    "WorldWrapper",
    "check_perturbation",
    "perturb",
]
