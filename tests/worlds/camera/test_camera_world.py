"""The camera world from a model file (worlds/camera/rendered_arm.py): any MuJoCo arm as velocity servos, the marker
at the kinematic tool point, and a camera-seen arm other than the UR3 trained and servoed from its MJCF and a preset.

Ground truth: the kinematic model of the same file (``MujocoArm``, itself tested against DH chains and closed
forms in test_mujoco_arm.py), MuJoCo's own joint state, and the tracker's reading against the projected site.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from paths import DATA

os.environ.setdefault("MUJOCO_GL", "egl")

from dmsnn.cli import main  # noqa: E402
from dmsnn.config import load_config  # noqa: E402
from dmsnn.errors import ConfigError, ModelFileError  # noqa: E402
from dmsnn.robots import arm_file_of, make_robot  # noqa: E402
from dmsnn.sensing import MarkerTracker  # noqa: E402
from dmsnn.worlds import camera  # noqa: E402
from dmsnn.worlds.camera.rendered_arm import MujocoCameraArm  # noqa: E402

CAMERA = {"pos_m": [1.4, 0.0, 0.45], "look_at_m": [0.3, 0.0, 0.3], "width": 320, "height": 240, "focal_px": 300.0}


@pytest.fixture(scope="module")
def urdf_arm(tmp_path_factory):
    """The test URDF (three hinges, a fixed tool link, an uncontrolled prismatic finger) without the mesh that is
    not on this machine, in the camera world with its three hinges controlled."""
    path = tmp_path_factory.mktemp("urdf") / "arm.urdf"
    text = (DATA / "three_link.urdf").read_text()
    mesh = '    <visual><geometry><mesh filename="package://not_installed/meshes/link1.stl"/></geometry></visual>\n'
    assert mesh in text
    path.write_text(text.replace(mesh, ""))
    robot = make_robot(
        {
            "kind": "mjcf",
            "file": str(path),
            "body": "tool",
            "joints": ["yaw", "shoulder", "elbow"],
            "home_deg": [0.0, -30.0, 60.0],
            "half_range_deg": 30,
        }
    )
    scene = MujocoCameraArm(robot.arm_file(), CAMERA)
    yield robot, scene
    scene.close()


@pytest.mark.render
def test_the_file_actuators_become_velocity_servos_on_every_one_dof_joint(urdf_arm):
    robot, scene = urdf_arm
    m = scene.model
    assert scene.n_joints == 3 and m.nu == 4  # yaw, shoulder, elbow and the finger's slide
    np.testing.assert_array_equal(m.actuator_gainprm[:, 0], 200.0)
    np.testing.assert_array_equal(m.actuator_biasprm[:, 2], -200.0)
    np.testing.assert_array_equal(m.body_gravcomp[1:], 1.0)


@pytest.mark.render
def test_the_marker_sits_at_the_kinematic_tool_point(urdf_arm):
    robot, scene = urdf_arm
    for q in robot.sample_joints(np.random.default_rng(0), 10):
        scene.place(q)
        np.testing.assert_array_equal(scene.read_joints(), q)
        np.testing.assert_allclose(scene.marker_world(), robot.fk(q), atol=1e-12)


@pytest.mark.render
def test_one_servo_moves_its_joint_and_the_arm_holds_still_under_gravity(urdf_arm):
    robot, scene = urdf_arm
    home = robot.home_rad
    scene.place(home)
    scene.send_velocity(np.zeros(3))
    scene.wait(1.0)
    assert np.abs(scene.read_joints() - home).max() < 1e-4
    assert abs(scene.data.qpos[-1]) < 1e-4  # the finger, not controlled, holds too
    for joint in range(3):
        scene.place(home)
        qdot = np.zeros(3)
        qdot[joint] = 0.3
        scene.send_velocity(qdot)
        scene.wait(0.5)
        dq = scene.read_joints() - home
        assert dq[joint] == pytest.approx(0.15, rel=0.03)
        assert np.abs(np.delete(dq, joint)).max() < 1e-3
    scene.stop()
    assert np.all(scene.data.ctrl == 0.0)
    with pytest.raises(ValueError, match="3 finite numbers"):
        scene.send_velocity(np.zeros(4))


@pytest.mark.render
def test_the_tracker_sees_the_marker_where_the_site_projects(urdf_arm):
    robot, scene = urdf_arm
    tracker = MarkerTracker.from_config(load_config("ur3-spatial")["vision"])
    for q in robot.sample_joints(np.random.default_rng(1), 5):
        scene.place(q)
        obs = tracker.detect(scene.capture())
        u, v = scene.intrinsics.project(scene.world_to_camera(robot.fk(q)))
        assert abs(obs.u - u) < 1.0 and abs(obs.v - v) < 1.0


def test_a_model_whose_meshes_are_missing_is_refused_naming_the_file(tmp_path):
    """The kinematic model drops meshes (frames do not need them); the camera world renders them, so it says which
    file it cannot load."""
    path = tmp_path / "arm.xml"
    path.write_text(
        '<mujoco><asset><mesh name="m" file="not_here.stl"/></asset><worldbody><body name="link">'
        '<joint name="a" axis="0 0 1"/><geom type="mesh" mesh="m"/><geom size="0.05"/><site name="tip" pos="0.3 0 0"/>'
        "</body></worldbody></mujoco>"
    )
    robot = make_robot({"kind": "mjcf", "file": str(path), "site": "tip", "joints": ["a"], "half_range_deg": 10})
    with pytest.raises(ValueError, match=r"robot.file .*arm.xml.*: the camera world cannot"):
        MujocoCameraArm(robot.arm_file(), CAMERA)


def test_the_camera_world_needs_a_robot_with_a_model_file():
    assert arm_file_of(make_robot(load_config("planar2dof")["robot"])) is None
    with pytest.raises(ConfigError, match='needs robot.kind "ur3" or "mjcf"'):
        load_config("planar2dof", ["world.kind=camera"])


@pytest.mark.render
def test_the_ur5e_camera_preset_sees_its_marker_over_its_joint_ranges():
    cfg = load_config("ur5e-camera")
    robot = make_robot(cfg["robot"])
    assert robot.n_joints == 4 and Path(cfg["robot"]["file"]).name == "ur5e.xml"
    scene = camera.make_scene(cfg)
    try:
        tracker = MarkerTracker.from_config(cfg["vision"])
        w, h = scene.intrinsics.width, scene.intrinsics.height
        for q in robot.sample_joints(np.random.default_rng(2), 8):
            scene.place(q)
            np.testing.assert_allclose(scene.marker_world(), robot.fk(q), atol=1e-12)
            obs = tracker.detect(scene.capture())
            assert 20 < obs.u < w - 20 and 20 < obs.v < h - 20
            np.testing.assert_allclose(obs.position_m, scene.world_to_camera(robot.fk(q)), atol=0.02)
    finally:
        scene.close()


@pytest.mark.render
@pytest.mark.slow
def test_the_ur5e_camera_preset_babbles_trains_and_servos_from_the_cli(tmp_path, capsys):
    """The two files of a camera-seen arm (its MJCF and a preset) through dmsnn train and dmsnn servo."""
    model, out = tmp_path / "m.npz", tmp_path / "s.json"
    small = ["--set", "training.iterations=60", "--set", "visual_servo.max_time_s=6"]
    assert main(["train", "ur5e-camera", *small, "--out", str(model), "--quiet"]) == 0
    assert (tmp_path / "m.babbling.npz").is_file()
    assert main(["servo", str(model), "--targets", "1", "--seed", "0", "--controller", "pinv", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["controller"] == "pinv" and res["n_targets"] == 1 and res["success_rate"] == 1.0
    assert "the MuJoCo arm, its rendered camera" in capsys.readouterr().out


def test_a_dataset_names_the_model_file_by_its_content_not_its_path(tmp_path):
    """A babbling run of an mjcf arm loads from another copy of the same file (another checkout), and is refused
    once the file's content changed."""
    cfg = load_config("ur5e-camera")
    data = {
        "theta": np.zeros((3, 4)),
        "thetadot": np.zeros((3, 4)),
        "xdot": np.zeros((3, 3)),
        "raw": np.zeros((3, 3)),
        "filtered": np.zeros((3, 3)),
        "time": np.arange(3) * 0.04,
        "marker_px": np.zeros((3, 2)),
        "marker_m": np.ones((3, 3)),
        "intrinsics": np.array([640.0, 480.0, 615.0, 615.0, 319.5, 239.5]),
        "lost_frames": np.array(0),
    }
    path = camera.save_dataset(tmp_path / "b.npz", data, cfg)
    copy = tmp_path / "elsewhere" / "ur5e.xml"
    copy.parent.mkdir()
    text = Path(cfg["robot"]["file"]).read_text()
    copy.write_text(text)
    moved = load_config("ur5e-camera", [f'robot.file="{copy}"'])
    np.testing.assert_array_equal(camera.load_dataset(path, moved)["theta"], data["theta"])
    edited = text.replace('model="ur5e"', 'model="ur5e-edited"')
    assert edited != text
    copy.write_text(edited)
    with pytest.raises(ModelFileError, match="another robot, camera or vision setup"):
        camera.load_dataset(path, moved)
