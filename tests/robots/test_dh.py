"""DH arms: the shipped tables at poses worked by hand, both conventions against elementary transforms, the
Jacobian against finite differences, the UR3 against its closed-form frames, and the robot config."""

from __future__ import annotations

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.errors import ConfigError
from dmsnn.robots import UR3, DHArm, DHTable, JointSubset, dh_model, dh_model_names, make_robot


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _tr(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def elementary_fk(table: DHTable, q: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """The tool point from a product of elementary transforms, in the order each convention defines."""
    t = np.eye(4)
    for i in range(table.n_joints):
        a, d = table.a_m[i], table.d_m[i]
        alpha, th = np.deg2rad(table.alpha_deg[i]), q[i] + np.deg2rad(table.offset_deg[i])
        if table.convention == "standard":
            t = t @ _rz(th) @ _tr(0, 0, d) @ _tr(a, 0, 0) @ _rx(alpha)
        else:
            t = t @ _rx(alpha) @ _tr(a, 0, 0) @ _rz(th) @ _tr(0, 0, d)
    return (t @ np.append(tool, 1.0))[:3]


def shipped(name: str) -> DHArm:
    table, info = dh_model(name)
    return DHArm(table, info["limits_deg"], info["flange_m"])


def test_shipped_models_are_listed():
    assert {"ur3", "ur5e", "panda"} <= set(dh_model_names())


@pytest.mark.parametrize(
    "name,expected",
    [
        # zero pose, from the published tables by hand: UR5e x = a2 + a3, y = -(d4 + d6), z = d1 - d5
        ("ur5e", [-0.425 - 0.3922, -(0.1333 + 0.0996), 0.1625 - 0.0997]),
        # Panda: x = a4 + a5 + a7, z = d1 + d3 + d5 - flange (the last twist turns z down)
        ("panda", [0.0825 - 0.0825 + 0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107]),
        ("ur3", [-0.24365 - 0.21325, -(0.11235 + 0.0819), 0.1519 - 0.08535]),
    ],
)
def test_zero_pose_flange_matches_the_table_by_hand(name, expected):
    arm = shipped(name)
    np.testing.assert_allclose(arm.fk(np.zeros(arm.n_joints)), expected, atol=1e-12)


@pytest.mark.parametrize("name", ["ur3", "ur5e", "panda"])
def test_fk_matches_elementary_transforms_and_jacobian_finite_differences(name):
    arm = shipped(name)
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(20, arm.n_joints)):
        np.testing.assert_allclose(arm.fk(q), elementary_fk(arm.table, q, arm.tool_offset_m), atol=1e-12)
        eps = 1e-6
        fd = np.stack([(arm.fk(q + eps * e) - arm.fk(q - eps * e)) / (2 * eps) for e in np.eye(arm.n_joints)], 1)
        np.testing.assert_allclose(arm.jacobian(q), fd, atol=1e-8)
        assert np.linalg.norm(arm.fk(q)) <= arm.workspace_reach_m


def test_flange_joint_does_not_move_the_flange_point():
    """The last joint turns the flange about its own axis: its Jacobian column is zero at the flange point."""
    for name in ("ur5e", "panda"):
        arm = shipped(name)
        q = np.random.default_rng(1).uniform(-1, 1, arm.n_joints)
        np.testing.assert_allclose(arm.jacobian(q)[:, -1], 0.0, atol=1e-12)


def test_ur3_is_its_table_and_keeps_its_frames():
    """The UR3 class is the shipped table; its flange frame is the standard-DH product of the published numbers."""
    ur3, rng = UR3(tool_offset_m=[0.0, 0.0, 0.02]), np.random.default_rng(2)
    table = dh_model("ur3")[0]
    for q in rng.uniform(-np.pi, np.pi, size=(10, 6)):
        np.testing.assert_allclose(ur3.fk(q), elementary_fk(table, q, np.array([0.0, 0.0, 0.02])), atol=1e-12)
        assert ur3.frames(q).shape == (7, 4, 4)


def test_modified_table_of_a_standard_chain_gives_the_same_point():
    """A planar 3-link chain written in both conventions (Craig's rows shift a and alpha by one joint)."""
    std = DHTable.from_mapping(
        {"convention": "standard", "a_m": [0.3, 0.2, 0.1], "d_m": [0, 0, 0], "alpha_deg": [0] * 3}
    )
    mod = DHTable.from_mapping(
        {"convention": "modified", "a_m": [0.0, 0.3, 0.2], "d_m": [0, 0, 0], "alpha_deg": [0] * 3}
    )
    q = np.array([0.3, -0.7, 1.1])
    np.testing.assert_allclose(DHArm(std).fk(q), DHArm(mod, tool_offset_m=[0.1, 0.0, 0.0]).fk(q), atol=1e-12)
    phi = np.cumsum(q)
    np.testing.assert_allclose(
        DHArm(std).fk(q)[:2],
        [
            0.3 * np.cos(phi[0]) + 0.2 * np.cos(phi[1]) + 0.1 * np.cos(phi[2]),
            0.3 * np.sin(phi[0]) + 0.2 * np.sin(phi[1]) + 0.1 * np.sin(phi[2]),
        ],
        atol=1e-12,
    )


def test_dh_robot_config_half_range_and_subset():
    arm = make_robot({"kind": "dh", "model": "panda", "half_range_deg": 30})
    home = np.array(dh_model("panda")[1]["home_deg"])
    assert isinstance(arm, DHArm) and arm.n_joints == 7
    np.testing.assert_allclose(np.rad2deg(arm.joint_ranges_rad).mean(axis=1), home, atol=1e-9)
    sub = make_robot(
        {"kind": "dh", "model": "ur5e", "active_joints": [2, 3], "joint_ranges_deg": [[-100, -80], [80, 100]]}
    )
    assert isinstance(sub, JointSubset) and sub.n_joints == 2
    q = np.deg2rad([-90.0, 90.0])
    full = np.deg2rad(dh_model("ur5e")[1]["home_deg"])
    np.testing.assert_allclose(sub.fk(q), shipped("ur5e").fk(full), atol=1e-12)


@pytest.mark.parametrize(
    "robot,match",
    [
        ({"kind": "dh", "half_range_deg": 30}, "robot.model"),
        ({"kind": "dh", "model": "kuka", "half_range_deg": 30}, "robot.model must be one of"),
        ({"kind": "dh", "model": "ur5e"}, "joint_ranges_deg or robot.half_range_deg"),
        ({"kind": "dh", "model": "ur5e", "half_range_deg": 200}, "half_range_deg"),
        ({"kind": "dh", "model": "ur5e", "half_range_deg": 30, "active_joints": [0]}, "active_joints"),
        ({"kind": "dh", "model": "ur5e", "half_range_deg": 30, "home_deg": [0.0]}, "home_deg must be 6"),
        ({"kind": "dh", "dh": {"convention": "craig", "a_m": [1], "d_m": [0], "alpha_deg": [0]}}, "convention"),
        (
            {
                "kind": "dh",
                "dh": {"convention": "standard", "a_m": [1, 2], "d_m": [0], "alpha_deg": [0, 0]},
                "home_deg": [0, 0],
                "half_range_deg": 10,
            },
            "d_m must be a flat list of 2",
        ),
        ({"kind": "dh", "model": "ur5e", "half_range_deg": 30, "speed": 1}, "not a dh robot setting"),
    ],
)
def test_bad_dh_robot_config_names_the_field(robot, match):
    with pytest.raises(ConfigError, match=match):
        load_config({"robot": robot})


@pytest.mark.parametrize("preset,joints", [("ur5e-kinematic", 6), ("panda-kinematic", 7)])
def test_many_joint_presets_load_with_a_budgeted_posture_code(preset, joints):
    from dmsnn.model.layouts import Task, make_layout

    cfg = load_config(preset)
    robot = make_robot(cfg["robot"])
    assert robot.n_joints == joints and robot.task_dim == 3
    layout = make_layout(cfg["network"], Task.differential_map(joints, 3))
    code, cells = layout.posture
    assert code == "centres" and cells * layout.directions <= cfg["network"]["conjunctive"]["max_input_neurons"]
