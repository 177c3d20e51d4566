"""Robot kinematics models and a config-driven factory."""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from dmsnn.robots.arm_file import ArmFile, arm_file_of
from dmsnn.robots.base import Kinematics, box_around, check_moves, joint_numbers, link_points, regularized_pinv
from dmsnn.robots.dh import DHArm, DHTable, dh_model, dh_model_names
from dmsnn.robots.planar import PlanarArm
from dmsnn.robots.ur3 import UR3, JointSubset

__all__ = [
    "ArmFile",
    "DHArm",
    "DHTable",
    "JointSubset",
    "Kinematics",
    "PlanarArm",
    "UR3",
    "arm_file_of",
    "dh_model",
    "dh_model_names",
    "joint_numbers",
    "link_points",
    "make_robot",
    "regularized_pinv",
]


def _numbers(params: Mapping[str, Any], *keys: str) -> None:
    """Each key must hold a (nested) list of real numbers: TOML booleans and strings are refused, not cast."""

    def ok(v: Any) -> bool:
        if isinstance(v, (list, tuple)):
            return len(v) > 0 and all(ok(x) for x in v)
        return isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) <= sys.float_info.max

    for key in keys:
        if not ok(params[key]):
            raise ValueError(f"robot.{key} must be a list of numbers (finite), got {params[key]!r}")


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


def _dh_ranges(params: Mapping[str, Any], home_deg: np.ndarray, limits_deg: np.ndarray, names: list[str]) -> np.ndarray:
    """``joint_ranges_deg`` as given, or ``half_range_deg`` around the home posture cut to the model's limits."""
    if ("joint_ranges_deg" in params) == ("half_range_deg" in params):
        raise ValueError("robot.joint_ranges_deg or robot.half_range_deg is required for kind 'dh' (one of them)")
    if "joint_ranges_deg" in params:
        _numbers(params, "joint_ranges_deg")
        return np.asarray(params["joint_ranges_deg"], dtype=float)
    return box_around(home_deg, limits_deg, params["half_range_deg"], names)


def _build_dh(params: Mapping[str, Any]) -> Kinematics:
    """A shipped DH arm (``model``) or a given table (``dh``), through ``active_joints`` (1-based, default all;
    the others stay at ``home_deg``, default the model's home), tool point = flange + ``tool_offset_m``."""
    allowed = ("model", "dh", "active_joints", "home_deg", "joint_ranges_deg", "half_range_deg", "tool_offset_m")
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(f"robot.{unknown[0]} is not a dh robot setting; allowed: {list(allowed)}")
    if ("model" in params) == ("dh" in params):
        raise ValueError(f"robot.model (one of {dh_model_names()}) or a robot.dh table is required (one of them)")
    if "model" in params:
        table, info = dh_model(params["model"])
    else:
        table, info = DHTable.from_mapping(params["dh"]), {}
    n = table.n_joints
    limits = np.asarray(info.get("limits_deg", [[-360.0, 360.0]] * n), dtype=float)
    for key in ("active_joints", "home_deg", "tool_offset_m"):
        if key in params:
            _numbers(params, key)
    if "home_deg" not in params and "home_deg" not in info:
        raise ValueError("robot.home_deg is required with a robot.dh table")
    home = np.asarray(params.get("home_deg", info.get("home_deg")), dtype=float)
    if home.shape != (n,):
        raise ValueError(f"robot.home_deg must be {n} angles (one per joint of the arm), got {home.tolist()}")
    active = [int(j) - 1 for j in params.get("active_joints", range(1, n + 1))]
    if not active or len(set(active)) != len(active) or not all(0 <= j < n for j in active):
        raise ValueError(
            f"robot.active_joints must be distinct joint numbers in [1, {n}]; got {params['active_joints']}"
        )
    ranges = _dh_ranges(params, home[active], limits[active], [str(j + 1) for j in active])
    tool = np.asarray(info.get("flange_m", [0.0, 0.0, 0.0]), dtype=float)
    tool = tool + np.asarray(params.get("tool_offset_m", [0.0, 0.0, 0.0]), dtype=float)
    if len(active) == n:  # every joint controlled: the arm itself, home only centres the ranges
        return DHArm(table, ranges.tolist(), tool)
    return JointSubset(DHArm(table, tool_offset_m=tool), active, np.deg2rad(home), ranges.tolist())


def _build_mjcf(params: Mapping[str, Any]) -> Kinematics:
    """An arm from an MJCF or URDF ``file`` (a path relative to its TOML file, or to the working directory when set
    on the command line): the end-effector ``site`` or ``body``, the controlled hinge ``joints`` (names), the
    others held at ``keyframe`` (default the first) or the controlled ones' ``home_deg``."""
    allowed = ("file", "site", "body", "joints", "keyframe", "home_deg", "half_range_deg", "joint_ranges_deg")
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(f"robot.{unknown[0]} is not an mjcf robot setting; allowed: {list(allowed)}")
    for key in ("file", "joints"):
        if key not in params:
            raise ValueError(f"robot.{key} is required for kind 'mjcf'")
    for key in ("file", "site", "body", "keyframe"):
        if key in params and (not isinstance(params[key], str) or not params[key]):
            raise ValueError(f"robot.{key} must be a non-empty string, got {params[key]!r}")
    joints = params["joints"]
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) and j for j in joints):
        raise ValueError(f"robot.joints must be a list of joint names, got {joints!r}")
    for key in ("joint_ranges_deg", "home_deg"):
        if key in params:
            _numbers(params, key)
    from dmsnn.robots.mujoco_arm import MujocoArm  # MuJoCo is imported on first use, as the camera scene imports it

    return MujocoArm(
        params["file"],
        joints,
        site=params.get("site"),
        body=params.get("body"),
        keyframe=params.get("keyframe"),
        half_range_deg=params.get("half_range_deg"),
        joint_ranges_deg=params.get("joint_ranges_deg"),
        home_deg=params.get("home_deg"),
    )


# Read-only registry: kind -> builder taking the section without "kind".
_BUILDERS: Mapping[str, Callable[[Mapping[str, Any]], Kinematics]] = MappingProxyType(
    {"planar": _build_planar, "ur3": _build_ur3, "dh": _build_dh, "mjcf": _build_mjcf}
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
        The constructed robot, checked to move its tool with finite kinematics (:func:`check_moves`).
    """
    kind = section.get("kind")
    if kind is None:
        raise ValueError(
            f"robot.kind is required: one of {sorted(_BUILDERS)} (a [robot] table describes the whole robot)"
        )
    if not isinstance(kind, str) or kind not in _BUILDERS:
        raise ValueError(f"robot.kind must be one of {sorted(_BUILDERS)}; got {kind!r}")
    params = {key: value for key, value in section.items() if key != "kind"}
    robot = _BUILDERS[kind](params)
    check_moves(robot, f"robot.file {params['file']!r}" if "file" in params else f"robot.kind {kind!r}")
    return robot
