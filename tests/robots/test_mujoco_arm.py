"""Arms from model files (robots/mujoco_arm.py): MJCF and URDF kinematics against independent ground truth
(the DH chain, a closed form, finite differences), the [robot] table's errors, and a URDF arm end to end."""

from __future__ import annotations

import pickle
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from paths import DATA

from dmsnn.config import load_config
from dmsnn.errors import ConfigError
from dmsnn.modelio import load_model, save_model
from dmsnn.robots import make_robot
from dmsnn.robots.mujoco_arm import MujocoArm
from dmsnn.settings_tree import load_settings
from dmsnn.training import train

URDF = DATA / "three_link.urdf"
UR5E_XML = Path(str(resources.files("dmsnn.robots").joinpath("assets/ur5e.xml")))
UR5E = {"kind": "mjcf", "file": str(UR5E_XML), "site": "attachment_site", "joints": [f"j{i}" for i in range(1, 7)]}
THREE = {"kind": "mjcf", "file": str(URDF), "body": "tool", "joints": ["yaw", "shoulder", "elbow"]}


def _ry(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def three_link_fk(q: np.ndarray) -> np.ndarray:
    """The test URDF's tool point in closed form (its joint origins and axes, read off the file)."""
    forearm = np.array([0.3, 0, 0]) + _ry(q[2]) @ np.array([0.25, 0, 0.02])
    return np.array([0, 0, 0.3]) + _rz(q[0]) @ _ry(q[1]) @ forearm


def finite_difference_jacobian(robot: MujocoArm, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return np.stack([(robot.fk(q + h * e) - robot.fk(q - h * e)) / (2 * h) for e in np.eye(robot.n_joints)], axis=1)


def test_shipped_ur5e_mjcf_is_the_dh_ur5e() -> None:
    mj = make_robot({**UR5E, "half_range_deg": 30})
    dh = make_robot({"kind": "dh", "model": "ur5e", "half_range_deg": 30})
    np.testing.assert_allclose(mj.joint_ranges_rad, dh.joint_ranges_rad, atol=1e-12)
    for q in mj.sample_joints(np.random.default_rng(0), 40):
        np.testing.assert_allclose(mj.fk(q), dh.fk(q), atol=1e-12)
        np.testing.assert_allclose(mj.jacobian(q), dh.jacobian(q), atol=1e-12)
    assert mj.workspace_reach_m == pytest.approx(dh.workspace_reach_m, abs=1e-9)


def test_urdf_fixed_tool_link_keeps_its_body_and_matches_the_closed_form() -> None:
    arm = make_robot({**THREE, "home_deg": [0.0, -30.0, 60.0], "half_range_deg": 30})
    assert arm.n_joints == 3 and arm.task_dim == 3
    np.testing.assert_allclose(np.rad2deg(arm.joint_ranges_rad), [[-30, 30], [-60, 0], [30, 90]], atol=1e-9)
    for q in arm.sample_joints(np.random.default_rng(1), 30):
        np.testing.assert_allclose(arm.fk(q), three_link_fk(q), atol=1e-12)
        np.testing.assert_allclose(arm.jacobian(q), finite_difference_jacobian(arm, q), atol=1e-8)
    # the bound from the base: 0.2 + 0.1 + 0.3 + |(0.25, 0.02)| m, and no posture exceeds it
    assert arm.workspace_reach_m == pytest.approx(0.6 + np.hypot(0.25, 0.02))


def test_mjcf_site_jacobian_matches_finite_differences_off_home() -> None:
    arm = make_robot({**UR5E, "joints": ["j2", "j3", "j4"], "keyframe": "home", "half_range_deg": 45})
    for q in arm.sample_joints(np.random.default_rng(2), 20):
        np.testing.assert_allclose(arm.jacobian(q), finite_difference_jacobian(arm, q), atol=1e-8)


def test_held_joints_stay_at_the_keyframe() -> None:
    full = make_robot({**UR5E, "half_range_deg": 30})
    sub = make_robot({**UR5E, "joints": ["j2", "j3"], "half_range_deg": 30})
    q = np.array([-1.2, 1.9])
    home = full.home_rad.copy()
    home[[1, 2]] = q
    np.testing.assert_allclose(sub.fk(q), full.fk(home), atol=1e-12)
    np.testing.assert_allclose(sub.jacobian(q), full.jacobian(home)[:, [1, 2]], atol=1e-12)


def test_a_pickled_arm_rebuilds_from_its_file() -> None:
    arm = make_robot({**THREE, "half_range_deg": 20})
    copy = pickle.loads(pickle.dumps(arm))
    q = np.array([0.1, -0.2, 0.3])
    np.testing.assert_array_equal(copy.fk(q), arm.fk(q))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"file": "/nonexistent/arm.xml"}, "robot.file '/nonexistent/arm.xml' does not exist"),
        ({"joints": ["yaw", "wrist"]}, r"robot.joints 'wrist' is not in the model; it has \['yaw', 'shoulder'"),
        ({"joints": ["yaw", "finger_slide"]}, "'finger_slide' is not a hinge joint"),
        ({"joints": ["yaw", "yaw"]}, "robot.joints must name distinct joints"),
        ({"joints": "yaw"}, "robot.joints must be a list of joint names"),
        ({"site": "tcp"}, "robot.site or robot.body"),
        ({"body": "gripper"}, r"robot.body 'gripper' is not in the model; it has \['world', 'base'"),
        ({"keyframe": "home"}, r"robot.keyframe 'home' is not in the model; it has \[\]"),
        ({"half_range_deg": 0}, r"robot.half_range_deg must be a number in \(0, 180\]"),
        ({"joint_ranges_deg": [[-10, 10], [-10, 10], [-10, 170]]}, "joint 'elbow' exceeds the model's limits"),
        ({"home_deg": [0, 0]}, "robot.home_deg must be 3 angles"),
        ({"home_deg": [0, 0, 170]}, "puts joint elbow at 170 deg, outside the model's limits"),
        ({"tool_offset_m": [0, 0, 0.1]}, "robot.tool_offset_m is not an mjcf robot setting"),
    ],
)
def test_bad_robot_tables_name_the_field(change: dict, message: str) -> None:
    section = {**THREE, "half_range_deg": 30, **change}
    if "joint_ranges_deg" in change:
        del section["half_range_deg"]
    with pytest.raises(ValueError, match=message):
        make_robot(section)


def test_a_file_that_is_not_a_model_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "arm.xml"
    bad.write_text("<mujoco><worldbody><body name='b'><joint name='j' type='hinge'/></body></mujoc>")
    with pytest.raises(ValueError, match="is not a model MuJoCo can load"):
        make_robot({**THREE, "file": str(bad), "body": "b", "joints": ["j"], "half_range_deg": 10})


def _toml(folder: Path, file: str, iterations: int) -> Path:
    path = folder / "arm.toml"
    path.write_text(
        f"""[robot]
kind = "mjcf"
file = "{file}"
body = "tool"
joints = ["yaw", "shoulder", "elbow"]
home_deg = [0.0, -30.0, 60.0]
half_range_deg = 30

[network]
layout = "conjunctive"

[training]
iterations = {iterations}
"""
    )
    return path


def test_robot_file_is_read_relative_to_its_toml(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "arm.urdf").write_bytes(URDF.read_bytes())
    cfg_path = _toml(tmp_path, "models/arm.urdf", 100)
    monkeypatch.chdir(DATA)  # anywhere but beside the TOML
    cfg = load_config(cfg_path)
    assert cfg["robot"]["file"] == str((tmp_path / "models" / "arm.urdf").resolve())


def test_urdf_arm_from_toml_trains_saves_and_is_checked_on_load(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(URDF.read_bytes())
    run = train(load_settings(_toml(tmp_path, "arm.urdf", 300)))
    record = run.model.meta["robot"]
    assert record["kind"] == "mjcf" and record["joints"] == ["yaw", "shoulder", "elbow"]
    assert record["file"] == str(urdf.resolve()) and len(record["sha256"]) == 64
    np.testing.assert_allclose(record["joint_ranges_deg"], [[-30, 30], [-60, 0], [30, 90]], atol=1e-6)
    save_model(run.model, tmp_path / "arm.npz")
    loaded = load_model(tmp_path / "arm.npz")
    q = loaded.postures.theta[0]
    np.testing.assert_allclose(loaded.robot.fk(q), three_link_fk(q), atol=1e-12)
    # the arm's file is edited after training (a longer forearm): the model refuses the arm it now describes
    urdf.write_text(URDF.read_text().replace('<origin xyz="0.3 0 0"', '<origin xyz="0.35 0 0"'))
    with pytest.raises(ConfigError, match=r"has changed since training.*differs by up to"):
        _ = load_model(tmp_path / "arm.npz").robot
