"""Tests for the UR3 kinematics, its joint-subset view, the MJCF model and the MuJoCo velocity servos.

Ground truth: a DH chain written here from elementary transforms (not the package's closed form),
poses worked by hand, central finite differences, and MuJoCo's own kinematics of the shipped MJCF.
"""

from __future__ import annotations

import os
from importlib import resources

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

from dmsnn.config import load_config  # noqa: E402
from dmsnn.robots import UR3, JointSubset, make_robot  # noqa: E402

# Published UR3 standard DH table (Universal Robots).
D1, A2, A3, D4, D5, D6 = 0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819
DH_D = (D1, 0.0, 0.0, D4, D5, D6)
DH_A = (0.0, A2, A3, 0.0, 0.0, 0.0)
DH_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)
MARKER_OFFSET = [0.0, 0.0, 0.02]


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def dh_flange(q: np.ndarray) -> np.ndarray:
    """Flange pose: product of Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), built from elementary matrices."""
    t = np.eye(4)
    for i in range(6):
        t = t @ _rz(q[i]) @ _trans(0, 0, DH_D[i]) @ _trans(DH_A[i], 0, 0) @ _rx(DH_ALPHA[i])
    return t


def dh_point(q: np.ndarray, tool=(0.0, 0.0, 0.0)) -> np.ndarray:
    return (dh_flange(q) @ np.append(np.asarray(tool, float), 1.0))[:3]


def random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, size=(n, 6))


# ----------------------------------------------------------------------------------------
# UR3 forward kinematics
# ----------------------------------------------------------------------------------------
def test_fk_matches_independent_dh_chain():
    rng = np.random.default_rng(1)
    robot = UR3()
    for q in random_q(rng, 200):
        np.testing.assert_allclose(robot.fk(q), dh_point(q), atol=1e-9, rtol=0)
        # frames()[6] is the full flange pose, orientation included
        np.testing.assert_allclose(robot.frames(q)[6], dh_flange(q), atol=1e-9, rtol=0)


def test_fk_with_tool_offset_matches_dh_chain():
    rng = np.random.default_rng(2)
    tool = [0.01, -0.03, 0.05]
    robot = UR3(tool_offset_m=tool)
    for q in random_q(rng, 200):
        np.testing.assert_allclose(robot.fk(q), dh_point(q, tool), atol=1e-9, rtol=0)


# All joints at zero. Frame 1 is at (0, 0, d1) with z1 = -y0 (Rx(+90)); a2 and a3 run along x0;
# d4 runs along z3 = z1 = -y0; Rx(+90) then makes z4 = -z0, so d5 goes down; Rx(-90) makes
# z5 = -y0, so d6 runs along -y0 and z6 = -y0:
#   x = a2 + a3 = -0.24365 - 0.21325 = -0.4569
#   y = -(d4 + d6) = -(0.11235 + 0.0819) = -0.19425
#   z = d1 - d5 = 0.1519 - 0.08535 = 0.06655
# The marker 0.02 m beyond the flange along z6 = -y0: y = -0.19425 - 0.02 = -0.21425.
#
# Upright pose q = (0, -90, 0, -90, 0, 0) deg: Rz(-90) turns x2 to -z0, so a2 and a3 stack up;
# Rz(-90) at joint 4 and Rx(+90) give z4 = +z0, so d5 also goes up; d4 and d6 along -y0:
#   x = 0
#   y = -(d4 + d6) = -0.19425
#   z = d1 - a2 - a3 + d5 = 0.1519 + 0.24365 + 0.21325 + 0.08535 = 0.69415
# (z6 = -y0 again, so the marker is at y = -0.21425.)
@pytest.mark.parametrize(
    ("q_deg", "flange", "marker"),
    [
        ([0, 0, 0, 0, 0, 0], [-0.4569, -0.19425, 0.06655], [-0.4569, -0.21425, 0.06655]),
        ([0, -90, 0, -90, 0, 0], [0.0, -0.19425, 0.69415], [0.0, -0.21425, 0.69415]),
    ],
)
def test_fk_known_poses(q_deg, flange, marker):
    q = np.deg2rad(q_deg)
    np.testing.assert_allclose(UR3().fk(q), flange, atol=1e-12)
    np.testing.assert_allclose(UR3(tool_offset_m=MARKER_OFFSET).fk(q), marker, atol=1e-12)


def test_fk_base_rotation_turns_the_point_about_z():
    # Joint 1 is the base axis z0: rotating it by theta rotates the whole point about z0.
    rng = np.random.default_rng(3)
    robot = UR3(tool_offset_m=MARKER_OFFSET)
    for q in random_q(rng, 20):
        theta = rng.uniform(-np.pi, np.pi)
        q2 = q.copy()
        q2[0] += theta
        c, s = np.cos(theta), np.sin(theta)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        np.testing.assert_allclose(robot.fk(q2), rot @ robot.fk(q), atol=1e-12)


def _fd_jacobian(fk, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for k in range(q.size):
        e = np.zeros_like(q)
        e[k] = h
        cols.append((fk(q + e) - fk(q - e)) / (2 * h))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize("tool", [[0.0, 0.0, 0.0], MARKER_OFFSET, [0.03, -0.02, 0.05]])
def test_jacobian_matches_central_differences(tool):
    rng = np.random.default_rng(4)
    robot = UR3(tool_offset_m=tool)
    for q in random_q(rng, 50):
        jac = robot.jacobian(q)
        assert jac.shape == (3, 6)
        np.testing.assert_allclose(jac, _fd_jacobian(robot.fk, q), atol=1e-6, rtol=0)


def test_fk_rejects_bad_q():
    robot = UR3()
    with pytest.raises(ValueError, match="q must be 6"):
        robot.fk(np.zeros(5))
    with pytest.raises(ValueError, match="q must be 6"):
        robot.fk(np.array([0, 0, np.nan, 0, 0, 0]))


@pytest.mark.parametrize("tool", [[0.0, 0.0], [0.0, np.inf, 0.0]])
def test_bad_tool_offset_raises(tool):
    with pytest.raises(ValueError, match="tool_offset_m"):
        UR3(tool_offset_m=tool)


# ----------------------------------------------------------------------------------------
# MJCF vs DH
# ----------------------------------------------------------------------------------------
def test_mjcf_sites_match_fk():
    path = resources.files("dmsnn.robots").joinpath("assets/ur3.xml")
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    assert model.nq == 6
    flange_fk = UR3()  # the marker the camera world adds at flange + tool offset: test_vision.py
    rng = np.random.default_rng(5)
    for q in random_q(rng, 100):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site("flange").xpos, flange_fk.fk(q), atol=1e-9, rtol=0)
        # flange orientation too: MuJoCo's site frame is DH frame 6
        np.testing.assert_allclose(
            data.site("flange").xmat.reshape(3, 3), flange_fk.frames(q)[6][:3, :3], atol=1e-9, rtol=0
        )


# ----------------------------------------------------------------------------------------
# JointSubset and the factory
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("preset", ["ur3-planar", "ur3-spatial"])
def test_joint_subset_equals_full_robot_with_home(preset):
    section = load_config(preset)["robot"]
    sub = make_robot(section)
    full = UR3(tool_offset_m=section["tool_offset_m"])
    active = np.asarray(section["active_joints"]) - 1
    home = np.deg2rad(section["home_deg"])
    rng = np.random.default_rng(6)
    qs = sub.sample_joints(rng, 50)
    ranges = np.deg2rad(section["joint_ranges_deg"])
    assert np.all((qs >= ranges[:, 0]) & (qs <= ranges[:, 1]))
    for q in qs:
        q_full = home.copy()
        q_full[active] = q
        np.testing.assert_allclose(sub.fk(q), dh_point(q_full, section["tool_offset_m"]), atol=1e-9, rtol=0)
        np.testing.assert_allclose(sub.fk(q), full.fk(q_full), atol=1e-15, rtol=0)
        np.testing.assert_allclose(sub.jacobian(q), full.jacobian(q_full)[:, active], atol=1e-15, rtol=0)
        np.testing.assert_allclose(sub.jacobian(q), _fd_jacobian(sub.fk, q), atol=1e-6, rtol=0)
        assert sub.in_joint_range(q)


@pytest.mark.parametrize(("preset", "n", "active"), [("ur3-planar", 3, [1, 2, 3]), ("ur3-spatial", 4, [0, 1, 2, 3])])
def test_make_robot_ur3_presets(preset, n, active):
    robot = make_robot(load_config(preset)["robot"])
    assert isinstance(robot, JointSubset)
    assert robot.n_joints == n
    assert robot.task_dim == 3
    assert robot.joint_ranges_rad.shape == (n, 2)
    assert robot.active.tolist() == active
    np.testing.assert_allclose(robot.robot.tool_offset_m, MARKER_OFFSET)


def test_planar_preset_moves_in_a_vertical_plane():
    # Joints 2, 3, 4 share the axis direction z1 = -y0 (q1 = 0); of the offsets only d4 runs along it,
    # and with q5 = -90 deg the wrist offsets d5, d6 and the tool lie in the x-z plane, so the marker
    # stays in the plane y = -d4 = -0.11235 m (the preset's "y = -0.112 m").
    robot = make_robot(load_config("ur3-planar")["robot"])
    for q in robot.sample_joints(np.random.default_rng(7), 30):
        assert robot.fk(q)[1] == pytest.approx(-D4, abs=1e-12)


def _ur3_section(**changes):
    section = {
        "kind": "ur3",
        "active_joints": [2, 3, 4],
        "home_deg": [0.0, -135.0, -20.0, 135.0, -90.0, 0.0],
        "joint_ranges_deg": [[-180.0, -90.0], [-45.0, 0.0], [90.0, 180.0]],
        "tool_offset_m": [0.0, 0.0, 0.02],
    }
    section.update(changes)
    return section


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"active_joints": [0, 2, 3]}, "active_joints"),
        ({"active_joints": [2, 3, 7]}, "active_joints"),
        ({"active_joints": [2, 2, 3]}, "active_joints"),
        ({"active_joints": []}, "active_joints"),
        ({"home_deg": [0.0, -135.0, -20.0, 135.0, -90.0]}, "home_deg"),
        ({"home_deg": [0.0, -135.0, -20.0, 135.0, -90.0, 0.0, 0.0]}, "home_deg"),
        ({"joint_ranges_deg": [[-180.0, -90.0], [-45.0, 0.0]]}, "joint_ranges_deg"),
        ({"joint_ranges_deg": [[-90.0, -180.0], [-45.0, 0.0], [90.0, 180.0]]}, "joint_ranges_deg"),
        ({"joint_ranges_deg": [[-180.0, -90.0], [-45.0, 0.0], [90.0, 400.0]]}, "joint_ranges_deg"),
        ({"joint_ranges_deg": [[-180.0, -90.0], [-45.0, float("nan")], [90.0, 180.0]]}, "joint_ranges_deg"),
        ({"tool_offset_m": [0.0, 0.02]}, "tool_offset_m"),
    ],
)
def test_make_robot_ur3_validation_names_field(changes, field):
    with pytest.raises(ValueError, match=field):
        make_robot(_ur3_section(**changes))


def test_make_robot_ur3_missing_and_unknown_keys():
    section = _ur3_section()
    del section["home_deg"]
    with pytest.raises(ValueError, match="home_deg"):
        make_robot(section)
    with pytest.raises(ValueError, match="link_lengths_m"):
        make_robot(_ur3_section(link_lengths_m=[0.3, 0.3]))


def test_joint_subset_direct_validation():
    robot = UR3()
    home = np.zeros(6)
    rng2 = [[-10.0, 10.0]] * 2
    with pytest.raises(ValueError, match="active_joints"):
        JointSubset(robot, [0, 6], home, rng2)
    with pytest.raises(ValueError, match="active_joints"):
        JointSubset(robot, [1, 1], home, rng2)
    with pytest.raises(ValueError, match="home_deg"):
        JointSubset(robot, [0, 1], np.zeros(4), rng2)
    with pytest.raises(ValueError, match="joint_ranges_deg"):
        JointSubset(robot, [0, 1], home, [[-10.0, 10.0]] * 3)
    sub = JointSubset(robot, [0, 1], home, rng2)
    with pytest.raises(ValueError, match="q must be 2"):
        sub.fk(np.zeros(3))


# ----------------------------------------------------------------------------------------
# MuJoCo velocity servos
# ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sim():
    """The camera world's UR3 with all six joints controlled (the scene's velocity servos on the shipped MJCF)."""
    from dmsnn.worlds.camera.rendered_arm import MujocoCameraArm

    cfg = load_config("ur3-planar")
    s = MujocoCameraArm(UR3(tool_offset_m=MARKER_OFFSET).arm_file(), cfg["camera"])
    yield s, np.deg2rad(cfg["robot"]["home_deg"])
    s.close()


@pytest.mark.render
def test_sim_holds_still_under_gravity(sim):
    s, home = sim
    s.place(home)
    q0 = s.read_joints()
    np.testing.assert_allclose(q0, home, atol=1e-12)
    s.send_velocity(np.zeros(6))
    s.wait(1.0)
    assert np.max(np.abs(s.read_joints() - q0)) < 1e-4
    assert s.time_s == pytest.approx(1.0, abs=1e-9)


def _servo_one_joint(s, home, joint, duration_s=0.5, speed=0.3):
    s.place(home)
    q0 = s.read_joints()
    qdot = np.zeros(6)
    qdot[joint] = speed
    s.send_velocity(qdot)
    s.wait(duration_s)
    return s.read_joints() - q0


@pytest.mark.render
@pytest.mark.parametrize("joint", range(6))
def test_velocity_servo_moves_one_joint_gravity_compensated_and_bounded(sim, joint):
    # Motion within 3 % (0.3 rad/s for 0.5 s = 0.15 rad; servo lag and the damping/kv steady-state
    # loss take ~1-3 %), coupling into the other joints bounded (1e-3 rad) and the same with gravity
    # off (so gravity plays no part in it), stop zeroes the commands, and no drift once the
    # transient is over.
    s, home = sim
    dq = _servo_one_joint(s, home, joint)
    assert dq[joint] == pytest.approx(0.15, rel=0.03)
    assert np.max(np.abs(np.delete(dq, joint))) < 1e-3, dq
    s.stop()
    assert np.all(s.data.ctrl == 0)
    late = _servo_one_joint(s, home, joint, duration_s=0.9) - _servo_one_joint(s, home, joint, duration_s=0.4)
    assert late[joint] == pytest.approx(0.15, rel=0.01)  # steady state: 0.3 rad/s * kv / (kv + damping)
    assert np.max(np.abs(np.delete(late, joint))) < 2e-4, late
    g = s.model.opt.gravity.copy()
    try:
        s.model.opt.gravity[:] = 0.0
        dq_no_g = _servo_one_joint(s, home, joint)
    finally:
        s.model.opt.gravity[:] = g
    np.testing.assert_allclose(dq, dq_no_g, atol=1e-9)


@pytest.mark.render
def test_marker_world_is_current_after_wait(sim):
    s, home = sim
    _servo_one_joint(s, home, 1)
    np.testing.assert_allclose(s.marker_world(), UR3(tool_offset_m=MARKER_OFFSET).fk(s.read_joints()), atol=1e-9)


@pytest.mark.render
def test_send_velocity_rejects_bad_input(sim):
    s, _ = sim
    with pytest.raises(ValueError, match="joint velocity"):
        s.send_velocity(np.zeros(5))
    with pytest.raises(ValueError, match="joint velocity"):
        s.send_velocity(np.array([0, 0, np.nan, 0, 0, 0]))


@pytest.mark.render
def test_camera_roll_turns_the_camera_about_its_optical_axis() -> None:
    """camera.roll_deg = a: the OpenCV camera axes turn by a about the viewing direction, so a point's camera-frame
    (x, y) turns by -a and its depth stays."""
    from dmsnn.config import load_config
    from dmsnn.worlds.camera import make_scene

    scenes = [make_scene(load_config("ur3-planar", [f"camera.roll_deg={a}"])) for a in (0.0, 30.0)]
    try:
        r0, r30 = (s.camera_rotation_cv for s in scenes)
        a = np.deg2rad(30.0)
        rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        np.testing.assert_allclose(r30, r0 @ rz, atol=1e-6)
        p0, p30 = (s.world_to_camera(s.marker_world()) for s in scenes)
        np.testing.assert_allclose(p30, rz.T @ p0, atol=1e-6)
    finally:
        for s in scenes:
            s.close()
