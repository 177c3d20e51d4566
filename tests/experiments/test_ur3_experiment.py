"""UR3 visual-servoing pipeline end to end on a tiny budget: babbling dataset, training, servo contract."""

import json

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control import LinearMapController, PinvController
from dmsnn.control.visual_servo import VisualServoSettings, visual_servo_trial
from dmsnn.errors import ModelFileError
from dmsnn.experiments import camera
from dmsnn.robots import make_robot
from dmsnn.sensing import ArmSubset, MarkerTracker
from dmsnn.settings_tree import load_settings
from dmsnn.worlds import camera as camera_world


@pytest.fixture(scope="module")
def cfg():
    return load_config("ur3-planar", ["training.iterations=200", "visual_servo.targets=2", "visual_servo.max_time_s=6"])


@pytest.fixture(scope="module")
def scene(cfg):
    s = camera_world.make_scene(cfg)
    yield s
    s.close()


@pytest.mark.render
def test_babbling_dataset_round_trip(cfg, scene, tmp_path):
    robot = make_robot(cfg["robot"])
    rng = np.random.default_rng(0)
    scene.place(robot.sample_joints(rng, 1)[0])  # the scene is an arm of the controlled joints, as URArm is
    data = camera_world.record_babbling(cfg, scene, scene, robot, 150, rng, scene.camera_rotation_cv)
    assert data["theta"].shape == (150, 3) and data["xdot"].shape == (150, 2) and data["thetadot"].shape == (150, 3)
    assert data["marker_px"].shape == (150, 2) and data["marker_m"].shape == (150, 3)
    np.testing.assert_array_equal(data["intrinsics"], [640, 480, 615.0, 615.0, 319.5, 239.5])
    # past the filter's start-up, the camera's filtered velocity follows the encoders' (true camera model x Jacobian)
    assert np.corrcoef(data["xdot"][10:].ravel(), data["enc_xdot"][10:].ravel())[0, 1] > 0.9
    # the unfiltered observation is where MuJoCo's marker projects
    scene_px = scene.intrinsics.project(scene.world_to_camera(scene.marker_world()))
    np.testing.assert_allclose(data["marker_px"][-1], scene_px, atol=0.5)
    path = camera_world.save_dataset(tmp_path / "b.npz", data, cfg)
    back = camera_world.load_dataset(path, cfg)
    np.testing.assert_array_equal(back["xdot"], data["xdot"])
    assert int(back["format_version"]) == camera_world.DATASET_VERSION == 2
    other = load_config("ur3-planar", ["camera.focal_px=500"])
    with pytest.raises(ModelFileError, match="another robot, camera or vision setup"):
        camera_world.load_dataset(path, other)
    with pytest.raises(ModelFileError, match="does not exist"):
        camera_world.load_dataset(tmp_path / "missing.npz", cfg)
    (tmp_path / "cut.npz").write_bytes(path.read_bytes()[:200])
    with pytest.raises(ModelFileError, match="corrupt"):
        camera_world.load_dataset(tmp_path / "cut.npz", cfg)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    bad_xdot = arrays["xdot"].copy()
    bad_xdot[3, 1] = np.nan
    for name, change, message in (
        ("nan", {"xdot": bad_xdot}, "xdot must be a finite array.*NaN"),
        ("short", {"thetadot": arrays["thetadot"][:-1]}, r"thetadot must be .* shape \(150, 3\)"),
    ):
        np.savez(tmp_path / f"{name}.npz", **{**arrays, **change})
        with pytest.raises(ModelFileError, match=message):
            camera_world.load_dataset(tmp_path / f"{name}.npz", cfg)
    # format 1 (dmsnn 0.3): trains, but has no observations for targets or the camera rotation
    old = {k: v for k, v in arrays.items() if k not in ("marker_px", "marker_m", "intrinsics", "meta")}
    camera = {k: v for k, v in cfg["camera"].items() if k != "roll_deg"}  # as 0.3.0 wrote it: no roll_deg yet
    meta = repr((1, cfg["robot"], camera, cfg["vision"])).encode()
    np.savez(tmp_path / "v1.npz", meta=np.frombuffer(meta, dtype=np.uint8), **old)
    v1 = camera_world.load_dataset(tmp_path / "v1.npz", cfg)
    assert int(v1["format_version"]) == 1 and "marker_m" not in v1
    with pytest.raises(ModelFileError, match=r"format 1\).*camera rotation.*dmsnn babble"):
        camera_world.estimate_camera_rotation(v1, robot, 0.04)
    future = repr((9, cfg["robot"], cfg["camera"], cfg["vision"])).encode()
    np.savez(tmp_path / "v9.npz", **{**arrays, "meta": np.frombuffer(future, dtype=np.uint8)})
    with pytest.raises(ModelFileError, match=r"unknown format .*formats \[1, 2\]"):
        camera_world.load_dataset(tmp_path / "v9.npz", cfg)


@pytest.mark.render
@pytest.mark.slow
def test_analytic_baseline_reaches_a_target(cfg, scene):
    """A whole arm in :class:`ArmSubset` of the task's joints is an arm of the controlled joints too."""
    robot = make_robot(cfg["robot"])
    settings = VisualServoSettings.from_config(cfg)
    rot = scene.camera_rotation_cv
    ctrl = PinvController(robot, jacobian=lambda q: (rot.T @ robot.jacobian(q))[:2])
    start, target = camera_world.make_targets(cfg, scene, robot)[0]
    scene.place(start)
    whole = ArmSubset(scene, range(robot.n_joints))
    trial = visual_servo_trial(whole, scene, MarkerTracker.from_config(cfg["vision"]), ctrl, target, settings)
    assert trial.success and not trial.lost
    assert trial.final_error_px < 3.0
    assert np.all(np.diff(np.linalg.norm(trial.pixel_error, axis=1))[5:] < 1.0)  # converges without overshooting


@pytest.mark.render
@pytest.mark.slow
def test_the_protocol_moves_to_each_start_then_servos_to_a_babbled_target(cfg, scene):
    """Babbling, the rotation estimate, the motion to the start and the servo trial, through RobotArm + Camera
    alone; MuJoCo's truth only checks the outcome."""
    robot = make_robot(cfg["robot"])
    scene.place(np.deg2rad(cfg["robot"]["home_deg"])[robot.active])
    arm, camera = scene, scene
    data = camera_world.babble(cfg, arm, camera, robot, 150)
    cal = camera_world.estimate_camera_rotation(data, robot, 0.04)
    assert camera_world.rotation_angle_deg(cal.rotation, scene.camera_rotation_cv) < 0.5
    tasks = camera_world.babbled_targets(data, robot, 2, 11, 0.04, camera.intrinsics)
    ctrl = camera_world.controllers_for(cfg, robot, None, cal.rotation, ["pinv"])
    trials = camera_world.run_trials(cfg, arm, camera, ctrl, tasks, progress=False)["pinv"]
    assert all(t.success for t in trials)
    # the uncontrolled joints held their home angles throughout
    home = np.deg2rad(cfg["robot"]["home_deg"])
    others = [0, 4, 5]
    np.testing.assert_allclose(scene.data.qpos[others], home[others], atol=1e-3)


@pytest.mark.render
def test_lost_marker_stops_the_trial(cfg, scene):
    class Blind:
        intrinsics = scene.intrinsics

        def capture(self):
            f = scene.capture()
            return type(f)(np.zeros_like(f.rgb), f.depth, f.intrinsics, f.time_s)

    robot = make_robot(cfg["robot"])
    start, target = camera_world.make_targets(cfg, scene, robot)[0]
    trial = visual_servo_trial(
        scene,
        Blind(),
        MarkerTracker.from_config(cfg["vision"]),
        LinearMapController(np.zeros((3, 2))),
        target,
        VisualServoSettings.from_config(cfg),
    )
    assert trial.lost and not trial.success
    assert np.all(scene.data.ctrl == 0)  # the arm was stopped


@pytest.mark.render
@pytest.mark.slow
def test_reproduce_quick_contract(tmp_path):
    one_target = load_config(
        "ur3-planar", ["training.iterations=200", "visual_servo.targets=1", "visual_servo.max_time_s=6"]
    )
    res = camera.reproduce(one_target, tmp_path, progress=False)
    data = json.loads((tmp_path / "results.json").read_text())
    for name in ("dmsnn", "pinv", "linear"):
        for key in ("success_rate", "n_targets", "median_time_to_reach_s", "final_error_px"):
            assert key in data[name]
    assert data["pinv"]["success_rate"] == 1.0
    assert data["camera_calibration"]["error_deg"] < 2.0
    assert np.linalg.det(np.array(data["camera_calibration"]["rotation"])) == pytest.approx(1.0)
    for f in (
        "train_3dof.png",
        "filter_3dof.png",
        "weights_update.png",
        "3dof_servoing.png",
        "3dof_servo.gif",
        "babbling.npz",
        "model.npz",
        "report.md",
    ):
        assert (tmp_path / f).stat().st_size > 0, f
    assert res["babbling"]["samples"] == 200


@pytest.mark.render
@pytest.mark.slow
def test_cli_trains_a_ur3_model_on_the_camera_then_servos_it(tmp_path):
    """`dmsnn train <ur3 preset>` learns from rendered babbling (camera-frame velocities, the task
    space `dmsnn servo` commands), saves that babbling for reuse, and `dmsnn servo` writes the JSON contract."""
    from dmsnn.cli import main
    from dmsnn.modelio import load_model

    path, again = tmp_path / "ur3.npz", tmp_path / "again.npz"
    args = ["train", "ur3-planar", "--set", "training.iterations=100", "--set", "visual_servo.max_time_s=6", "--quiet"]
    assert main([*args, "--out", str(path)]) == 0
    model = load_model(path)
    assert sorted(k for k in model.ranges if k.startswith("xdot")) == ["xdot1", "xdot2"]  # image velocities
    assert main([*args, "--out", str(again), "--dataset", str(tmp_path / "ur3.babbling.npz")]) == 0
    np.testing.assert_array_equal(load_model(again).weights.exc, model.weights.exc)
    out = tmp_path / "servo.json"
    assert main(["servo", str(path), "--targets", "1", "--seed", "5", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["controller"] == "dmsnn" and res["n_targets"] == 1 and len(res["final_error_px"]) == 1
    assert 0.0 <= res["success_rate"] <= 1.0
    assert main(["servo", str(path), "--targets", "1", "--seed", "5", "--controller", "pinv", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["controller"] == "pinv" and res["success_rate"] == 1.0  # the known-model baseline reaches it


def test_cli_train_rejects_a_dataset_for_a_kinematic_robot(tmp_path, capsys):
    from dmsnn.cli import main

    assert main(["train", "planar2dof", "--dataset", str(tmp_path / "b.npz"), "--out", str(tmp_path / "m.npz")]) == 2
    assert "camera-world configs only" in capsys.readouterr().err


class KinematicArm:
    """A RobotArm with no simulator: joints integrate the commanded velocities exactly."""

    n_joints = 6

    def __init__(self, q: np.ndarray) -> None:
        self.q, self.qdot, self.t = np.array(q, dtype=float), np.zeros(6), 0.0

    def read_joints(self) -> np.ndarray:
        return self.q.copy()

    def send_velocity(self, qdot: np.ndarray) -> None:
        self.qdot = np.array(qdot, dtype=float)

    def wait(self, duration_s: float) -> None:
        self.q += self.qdot * duration_s
        self.t += duration_s

    def stop(self) -> None:
        self.qdot[:] = 0.0


class DrawnCamera:
    """A Camera with no simulator: draws the green marker disc (and its front depth) with OpenCV."""

    def __init__(self, arm: KinematicArm, robot, rotation: np.ndarray, position: np.ndarray) -> None:
        from dmsnn.sensing.camera import CameraIntrinsics

        self.arm, self.robot, self.rot, self.pos = arm, robot, rotation, position
        self.intrinsics = CameraIntrinsics(640, 480, 615.0, 615.0, 319.5, 239.5)

    def marker_camera(self) -> np.ndarray:
        return self.rot.T @ (self.robot.fk(self.arm.q[self.robot.active]) - self.pos)

    def capture(self):
        import cv2

        from dmsnn.sensing import Frame

        p = self.marker_camera()
        u, v = self.intrinsics.project(p)
        radius = int(round(self.intrinsics.fx * 0.02 / p[2]))
        rgb = np.zeros((480, 640, 3), np.uint8)
        cv2.circle(rgb, (int(round(u)), int(round(v))), radius, (0, 255, 0), -1)
        depth = np.where(rgb[..., 1] > 0, p[2] - 0.02, 0.0).astype(np.float32)
        return Frame(rgb, depth, self.intrinsics, self.arm.t)


def test_babbling_records_through_the_interfaces_alone():
    """No MuJoCo: a kinematic arm and an OpenCV-drawn camera give a dataset whose camera-frame
    velocity follows the true one (rotation x Jacobian x encoder velocity), ready for training."""
    from dmsnn.training.datasets import Samples
    from dmsnn.training.trainer import train_samples

    cfg = load_config("ur3-planar", ["training.iterations=60"])
    robot = make_robot(cfg["robot"])
    rng = np.random.default_rng(4)
    arm = KinematicArm(robot.full(robot.sample_joints(rng, 1)[0]))
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # camera z along base +y, y down
    camera = DrawnCamera(arm, robot, rotation, np.array([0.34, -1.35, 0.29]))
    data = camera_world.record_babbling(cfg, ArmSubset(arm, robot.active), camera, robot, 80, rng)
    assert "enc_xdot" not in data and data["lost_frames"] == 0
    truth = np.array([(rotation.T @ robot.jacobian(q) @ qd)[:2] for q, qd in zip(data["theta"], data["thetadot"])])
    assert np.corrcoef(data["xdot"][10:].ravel(), truth[10:].ravel())[0, 1] > 0.9
    np.testing.assert_allclose(np.diff(data["time"]), 1.0 / 25.0)
    samples = Samples(data["theta"], data["xdot"], data["thetadot"])
    model = train_samples(load_settings(cfg), robot.joint_ranges_rad, samples).model
    assert model.linear_map.shape == (3, 2)
    with pytest.raises(ValueError, match="exposes 6 joints, the task controls 3.*ArmSubset"):
        camera_world.record_babbling(cfg, arm, camera, robot, 5, rng)  # a whole arm: wrap it


def _tilted(rotation: np.ndarray, axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """``rotation`` turned by ``angle_deg`` about ``axis`` (Rodrigues)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.radians(angle_deg)
    return (np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * kx @ kx) @ rotation


@pytest.mark.parametrize(
    ("preset", "rotation", "position"),
    [
        ("ur3-planar", [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]], [0.34, -1.35, 0.29]),
        ("ur3-spatial", [[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [1.25, 0.07, 0.24]),
    ],
)
def test_the_camera_rotation_is_recovered_from_babbling(preset, rotation, position):
    """No MuJoCo: a tilted camera of known rotation; Procrustes on the babbling data finds it within 0.5 deg."""
    cfg = load_config(preset)
    robot = make_robot(cfg["robot"])
    rng = np.random.default_rng(2)
    arm = KinematicArm(robot.full(robot.sample_joints(rng, 1)[0]))
    true = _tilted(np.array(rotation), [0.3, -0.5, 0.8], 7.0)
    camera = DrawnCamera(arm, robot, true, np.array(position))
    data = camera_world.record_babbling(cfg, ArmSubset(arm, robot.active), camera, robot, 300, rng)
    cal = camera_world.estimate_camera_rotation(data, robot, 1.0 / 25.0)
    assert camera_world.rotation_angle_deg(cal.rotation, true) < 0.5
    assert np.linalg.det(cal.rotation) == pytest.approx(1.0)
    assert cal.relative_residual < 0.5 and cal.n_pairs > 250  # the drawn disc snaps to whole pixels
