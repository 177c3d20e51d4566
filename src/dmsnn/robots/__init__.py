"""Robot kinematics models and a config-driven factory."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from dmsnn.robots.base import Kinematics, regularized_pinv
from dmsnn.robots.planar import PlanarArm
from dmsnn.robots.ur3 import UR3, JointSubset

__all__ = ["JointSubset", "Kinematics", "PlanarArm", "UR3", "make_robot", "regularized_pinv"]


def _numbers(params: Mapping[str, Any], *keys: str) -> None:
    """Each key must hold a (nested) list of real numbers: TOML booleans and strings are refused, not cast."""

    def ok(v: Any) -> bool:
        if isinstance(v, (list, tuple)):
            return len(v) > 0 and all(ok(x) for x in v)
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    for key in keys:
        if not ok(params[key]):
            raise ValueError(f"robot.{key} must be a list of numbers, got {params[key]!r}")


def _build_planar(params: Mapping[str, Any]) -> Kinematics:
    """Build a :class:`PlanarArm` from the ``[robot]`` keys other than ``kind``."""
    required = ("link_lengths_m", "joint_ranges_deg")
    missing = [key for key in required if key not in params]
    if missing:
        raise ValueError(f"robot.{missing[0]} is required for kind 'planar'")
    unknown = sorted(set(params) - set(required))
    if unknown:
        raise ValueError(f"robot.{unknown[0]} is not a planar robot setting; allowed: {list(required)}")
    _numbers(params, *required)
    return PlanarArm(params["link_lengths_m"], params["joint_ranges_deg"])


def _build_ur3(params: Mapping[str, Any]) -> Kinematics:
    """A UR3 seen through ``active_joints`` (1-based; the others stay at ``home_deg``), tool point = marker centre."""
    required = ("active_joints", "home_deg", "joint_ranges_deg", "tool_offset_m")
    missing = [key for key in required if key not in params]
    if missing:
        raise ValueError(f"robot.{missing[0]} is required for kind 'ur3'")
    unknown = sorted(set(params) - set(required))
    if unknown:
        raise ValueError(f"robot.{unknown[0]} is not a ur3 robot setting; allowed: {list(required)}")
    _numbers(params, *required)
    try:
        active = [int(j) - 1 for j in params["active_joints"]]
        home = [float(x) for x in params["home_deg"]]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"robot.active_joints and robot.home_deg must be lists of numbers: {exc}") from exc
    return JointSubset(UR3(tool_offset_m=params["tool_offset_m"]), active, np.deg2rad(home), params["joint_ranges_deg"])


# Read-only registry: kind -> builder taking the section without "kind".
_BUILDERS: Mapping[str, Callable[[Mapping[str, Any]], Kinematics]] = MappingProxyType(
    {"planar": _build_planar, "ur3": _build_ur3}
)


def make_robot(section: Mapping[str, Any]) -> Kinematics:
    """Build a robot from a config section such as ``{"kind": "planar", ...}``.

    Parameters
    ----------
    section : Mapping[str, Any]
        ``kind`` selects the model; the remaining keys are its constructor
        arguments (for ``"planar"``: ``link_lengths_m``, ``joint_ranges_deg``).

    Returns
    -------
    Kinematics
        The constructed robot.
    """
    kind = section.get("kind")
    if kind is None:
        raise ValueError(
            f"robot.kind is required: one of {sorted(_BUILDERS)} (a [robot] table describes the whole robot)"
        )
    if not isinstance(kind, str) or kind not in _BUILDERS:
        raise ValueError(f"robot.kind must be one of {sorted(_BUILDERS)}; got {kind!r}")
    params = {key: value for key, value in section.items() if key != "kind"}
    return _BUILDERS[kind](params)
