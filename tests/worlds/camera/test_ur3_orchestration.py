"""The UR3 orchestration pieces on their own, without MuJoCo: arm views, commanded motions, the camera-rotation
fit, targets from the babbled workspace, and the --robot / --camera / --target-px parsers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmsnn.config import load_config
from dmsnn.errors import ConfigError, DmsnnError, ModelFileError
from dmsnn.robots import make_robot
from dmsnn.sensing import ArmSubset, CameraIntrinsics, DryRunArm, RobotArm
from dmsnn.worlds import camera as camera_world
from dmsnn.worlds.camera.servo_protocol import parse_target_px

INTRINSICS = CameraIntrinsics(640, 480, 615.0, 615.0, 319.5, 239.5)


class LaggingArm:
    """A RobotArm of ``n`` joints whose velocity follows the command with a first-order lag (time constant tau)."""

    def __init__(self, q: np.ndarray, tau_s: float = 0.03) -> None:
        self.q = np.array(q, dtype=float)
        self.n_joints = len(self.q)
        self.qdot, self.cmd, self.tau, self.sent = np.zeros(self.n_joints), np.zeros(self.n_joints), tau_s, []

    def read_joints(self) -> np.ndarray:
        return self.q.copy()

    def send_velocity(self, qdot: np.ndarray) -> None:
        self.cmd = np.array(qdot, dtype=float)
        self.sent.append(self.cmd.copy())

    def wait(self, duration_s: float) -> None:
        for _ in range(int(round(duration_s / 0.002))):
            self.qdot += (self.cmd - self.qdot) * 0.002 / self.tau
            self.q += self.qdot * 0.002

    def stop(self) -> None:
        self.cmd[:] = 0.0
        self.qdot[:] = 0.0


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_arm_subset_reads_and_commands_only_its_joints():
    whole = LaggingArm(np.arange(6) * 0.1)
    arm = ArmSubset(whole, [1, 2, 3])
    assert isinstance(arm, RobotArm) and arm.n_joints == 3
    np.testing.assert_allclose(arm.read_joints(), [0.1, 0.2, 0.3])
    arm.send_velocity(np.array([0.5, -0.5, 0.25]))
    np.testing.assert_array_equal(whole.sent[-1], [0.0, 0.5, -0.5, 0.25, 0.0, 0.0])  # the others get 0 rad/s
    with pytest.raises(ValueError, match="3 joint velocities"):
        arm.send_velocity(np.zeros(6))
    with pytest.raises(ValueError, match="beyond the arm's 6 joints"):
        ArmSubset(whole, [4, 6])


def test_dry_run_arm_reads_but_sends_nothing():
    inner = LaggingArm(np.zeros(3))
    lines: list[str] = []
    dry = DryRunArm(inner, lines.append)
    dry.send_velocity(np.array([0.1, 0.0, -0.2]))
    dry.wait(0.1)
    dry.stop()
    assert inner.sent == [] and np.all(inner.q == 0.0)
    assert lines == ["dry run: would send [+0.1000, +0.0000, -0.2000] rad/s", "dry run: would stop"]
    with pytest.raises(ValueError, match="finite"):
        dry.send_velocity(np.array([np.nan, 0.0, 0.0]))


@settings(max_examples=25, deadline=None)
@given(
    start=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
    goal=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
    speed=st.floats(0.1, 1.0),
)
def test_move_to_reaches_the_posture_on_a_straight_line_under_the_speed_cap(start, goal, speed):
    arm = LaggingArm(np.array(start))
    move = camera_world.MoveSettings(speed_rad_s=speed, timeout_s=60.0, period_s=0.02)
    elapsed = camera_world.move_to(arm, np.array(goal), move)
    assert np.max(np.abs(arm.q - goal)) <= 5e-3  # within tolerance when commanded, then the lag settles
    assert elapsed < 60.0 and np.all(arm.cmd == 0.0)  # stopped at the end
    sent = np.array(arm.sent).reshape(-1, 4)
    assert np.all(np.abs(sent) <= speed + 1e-12)
    if len(sent):  # the first command points straight at the goal
        d = np.array(goal) - np.array(start)
        np.testing.assert_allclose(sent[0] / np.linalg.norm(sent[0]), d / np.linalg.norm(d), atol=1e-9)


def test_move_to_times_out_and_stops_when_the_arm_does_not_move():
    arm = DryRunArm(LaggingArm(np.zeros(3)), lambda _: None)
    with pytest.raises(camera_world.MotionTimeout, match=r"did not reach .* within 0.1 s .*stopped"):
        camera_world.move_to(arm, np.array([0.5, 0.0, 0.0]), camera_world.MoveSettings(timeout_s=0.1, period_s=0.02))
    assert len(arm.commands) == 5 and arm.n_stops == 1
    with pytest.raises(ValueError, match="3 finite joint angles"):
        camera_world.move_to(arm, np.zeros(2), camera_world.MoveSettings())


def test_check_in_ranges_names_the_joint_outside():
    robot = make_robot(load_config("ur3-planar")["robot"])
    camera_world.check_in_ranges(np.deg2rad([-135.0, -20.0, 135.0]), robot)
    camera_world.check_in_ranges(np.deg2rad([-135.0, 4.0, 135.0]), robot)  # a stop's overshoot: moved back in
    with pytest.raises(DmsnnError, match=r"joint 3 at 10.0 deg is outside \[-45, 0\] \(by more than 5 deg\).*home"):
        camera_world.check_in_ranges(np.deg2rad([-135.0, 10.0, 135.0]), robot)


@pytest.mark.parametrize("planar", [False, True])
def test_procrustes_recovers_a_known_rotation_from_noisy_velocities(planar):
    """Velocities ẋ_cam = Rᵀ a + noise; in the planar case a spans only a plane (rank 2)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        r = random_rotation(rng)
        a = rng.normal(0.0, 0.1, size=(2000, 3))
        if planar:
            a[:, 1] = 0.0  # the UR3 planar task: the marker moves in a plane of the base frame
        b = a @ r + rng.normal(0.0, 0.02, size=a.shape)  # rows: (Rᵀ a_i)ᵀ = a_iᵀ R, 20 % noise
        q = camera_world.procrustes_rotation(a, b)
        assert np.linalg.det(q) == pytest.approx(1.0)
        assert camera_world.rotation_angle_deg(q.T, r) < 1.0


def test_procrustes_never_returns_a_reflection():
    rng = np.random.default_rng(4)
    a = rng.normal(size=(100, 3))
    mirrored = a * np.array([1.0, 1.0, -1.0])  # best orthogonal fit: a reflection
    q = camera_world.procrustes_rotation(a, mirrored)
    assert np.linalg.det(q) == pytest.approx(1.0)


def test_rotation_angle():
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert camera_world.rotation_angle_deg(np.eye(3), rz) == pytest.approx(90.0)
    assert camera_world.rotation_angle_deg(rz, rz) == pytest.approx(0.0, abs=1e-6)


def _dataset(robot, n: int = 400, period: float = 0.04) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    theta = robot.sample_joints(rng, n)
    time_s = np.arange(n) * period
    time_s[200:] += period  # a lost frame: row 200 does not follow row 199
    return {
        "theta": theta,
        "time": time_s,
        "marker_px": rng.uniform(0, 400, size=(n, 2)),
        "marker_m": np.column_stack([rng.normal(size=(n, 2)), rng.uniform(0.5, 1.5, n)]),
        "intrinsics": np.array([640, 480, 615.0, 615.0, 319.5, 239.5]),
    }


def test_babbled_targets_are_seeded_observations_taken_inside_the_ranges():
    robot = make_robot(load_config("ur3-spatial")["robot"])
    data = _dataset(robot)
    data["theta"][50] = robot.joint_ranges_rad[:, 1] + 0.01  # row 49's frame was taken outside the ranges
    tasks = camera_world.babbled_targets(data, robot, 20, 100, 0.04, INTRINSICS)
    again = camera_world.babbled_targets(data, robot, 20, 100, 0.04, INTRINSICS)
    other = camera_world.babbled_targets(data, robot, 20, 200, 0.04, INTRINSICS)
    assert [t.target.u for t in tasks] == [t.target.u for t in again] != [t.target.u for t in other]
    rows = [int(np.flatnonzero(data["marker_px"][:, 0] == t.target.u)[0]) for t in tasks]
    assert len(set(rows)) == 20 and 49 not in rows and 199 not in rows and 399 not in rows
    for task, k in zip(tasks, rows):
        assert task.target.depth_m == data["marker_m"][k, 2]
        assert robot.in_joint_range(task.start) and robot.in_joint_range(data["theta"][k + 1])
    with pytest.raises(DmsnnError, match="fewer than the 1000 targets"):
        camera_world.babbled_targets(data, robot, 1000, 100, 0.04)
    with pytest.raises(ModelFileError, match="recorded by a camera with intrinsics"):
        camera_world.babbled_targets(data, robot, 2, 100, 0.04, CameraIntrinsics(1280, 720, 900.0, 900.0, 639.5, 359.5))


def test_pixel_targets_are_checked_against_the_image_and_the_task():
    obs = camera_world.pixel_target(320.0, 200.0, 850.0, INTRINSICS, spatial=True)
    assert obs.depth_m == pytest.approx(0.85)
    np.testing.assert_allclose(obs.position_m, INTRINSICS.back_project(320.0, 200.0, 0.85))
    assert np.isnan(camera_world.pixel_target(320.0, 200.0, None, INTRINSICS, spatial=False).depth_m)
    with pytest.raises(ConfigError, match="--target-px 700,10 lies outside the 640 x 480 image"):
        camera_world.pixel_target(700.0, 10.0, None, INTRINSICS, spatial=False)
    with pytest.raises(ConfigError, match="U,V,DEPTH_MM for the spatial task"):
        camera_world.pixel_target(10.0, 10.0, None, INTRINSICS, spatial=True)
    with pytest.raises(ConfigError, match=r"depth must be in \(0, 10000\] mm"):
        camera_world.pixel_target(10.0, 10.0, -5.0, INTRINSICS, spatial=True)
    assert parse_target_px("320,240") == (320.0, 240.0, None)
    assert parse_target_px("320.5,240,800") == (320.5, 240.0, 800.0)
    for bad in ("320", "1,2,3,4", "a,b", "1,nan"):
        with pytest.raises(ConfigError, match="--target-px must be U,V or U,V,DEPTH_MM"):
            parse_target_px(bad)


@pytest.mark.parametrize(
    ("robot", "camera", "expected"),
    [
        (None, None, camera_world.DeviceChoice()),
        ("sim", "sim", camera_world.DeviceChoice()),
        ("ur:192.168.1.10", "realsense", camera_world.DeviceChoice("ur", "192.168.1.10", "realsense", None)),
        (
            "ur:ur3-lab.local",
            "realsense:012345678901",
            camera_world.DeviceChoice("ur", "ur3-lab.local", "realsense", "012345678901"),
        ),
        ("ur:fe80::1", "realsense", camera_world.DeviceChoice("ur", "fe80::1", "realsense", None)),
    ],
)
def test_device_flags_are_parsed(robot, camera, expected):
    assert camera_world.parse_devices(robot, camera) == expected


@pytest.mark.parametrize("robot", ["ur:", "ur", "ur:bad host", "ur:300.1.1.1", "ur:-lab", "kuka:10.0.0.1"])
def test_a_bad_robot_flag_is_refused_naming_it(robot):
    with pytest.raises(ConfigError, match="--robot must be sim or ur:HOST"):
        camera_world.parse_devices(robot, "realsense")


@pytest.mark.parametrize("camera", ["kinect", "realsense:", "realsense:a b", "realsense:x:y"])
def test_a_bad_camera_flag_is_refused_naming_it(camera):
    with pytest.raises(ConfigError, match="--camera must be sim, realsense or realsense:SERIAL"):
        camera_world.parse_devices("ur:10.0.0.1", camera)


@pytest.mark.parametrize(("robot", "camera"), [("ur:10.0.0.1", "sim"), ("sim", "realsense"), (None, "realsense")])
def test_a_real_arm_needs_the_real_camera(robot, camera):
    with pytest.raises(ConfigError, match="the simulated camera sees only the simulated arm"):
        camera_world.parse_devices(robot, camera)
