"""The shape-servo loop, babbling and the baseline controllers."""

import math

import numpy as np
import pytest
from PIL import Image

from dmsnn.control.controllers import Controller
from dmsnn.errors import ConfigError, SensorError
from dmsnn.plotting import save_gif
from dmsnn.worlds.cable import (
    SHIPPED,
    Babble,
    BroydenController,
    CableCamera,
    CablePlant,
    CableSpec,
    FdJacobianController,
    FourierFeatures,
    LinearMapController,
    ServoSettings,
    ShapeTask,
    TruthSensor,
    VisionSensor,
    babble,
    clip_step,
    fd_jacobian,
    make_tasks,
    plant_probe,
    random_poses,
    shape_servo_trial,
)
from dmsnn.worlds.cable.film import FilmingSensor, pick_frames, trial_frames
from dmsnn.worlds.cable.shape_servo import DRAWS_PER_TASK, start_rms_m


@pytest.fixture(scope="module")
def world():
    plant = CablePlant(SHIPPED)
    return plant, TruthSensor(plant, FourierFeatures(2))


def _task_at(plant, sensor, start, target):
    plant.reset(target)
    reading = sensor.read()
    return ShapeTask(np.asarray(start), np.asarray(target), reading.points_m)


def _trial(plant, sensor, controller, task, settings=None):
    return shape_servo_trial(plant, sensor, controller, task.target_points, settings, start=task.start)


class Constant:
    """A controller that always asks for the same pose velocity."""

    name = "constant"

    def __init__(self, qdot):
        self.qdot = np.asarray(qdot, dtype=float)

    def reset(self, q):
        pass

    def command(self, q, v_desired):
        return self.qdot


def test_settings_are_validated():
    with pytest.raises(ConfigError, match="max_steps"):
        ServoSettings(max_steps=0)
    with pytest.raises(ConfigError, match="gain"):
        ServoSettings(gain=5.0)


def test_steps_are_clipped_per_component():
    out = clip_step(np.array([0.01, -0.001, -0.2]), ServoSettings())
    np.testing.assert_allclose(out, [0.003, -0.001, -math.radians(3)])


def test_the_baselines_follow_the_package_controller_protocol(world):
    plant, sensor = world
    for controller in (
        FdJacobianController(lambda: fd_jacobian(plant, sensor)),
        BroydenController(plant_probe(plant, sensor), plant.lo, plant.hi),
        LinearMapController(np.zeros((3, 6))),
    ):
        assert isinstance(controller, Controller)


def test_fd_jacobian_restores_the_plant(world):
    plant, sensor = world
    plant.reset()
    before = plant.centerline_m()
    jac = fd_jacobian(plant, sensor)
    assert jac.shape == (6, 3) and np.all(np.isfinite(jac))
    np.testing.assert_array_equal(plant.centerline_m(), before)
    np.testing.assert_allclose(plant.pose, SHIPPED.home)
    # a0_x follows the gripper's x with a gain of order one
    assert 0.1 < jac[0, 0] < 2.0


def test_fd_oracle_reaches_a_nearby_shape(world):
    plant, sensor = world
    task = _task_at(plant, sensor, SHIPPED.home, np.array([0.23, -0.03, math.radians(10)]))
    controller = FdJacobianController(lambda: fd_jacobian(plant, sensor))
    result = _trial(plant, sensor, controller, task)
    assert result.success and 0 < result.steps < 40
    assert result.final_rms_m < 2e-3 and result.rms_m[0] > 5e-3
    assert len(result.poses) == len(result.rms_m) == result.steps + 1
    assert np.all(np.abs(result.poses[-1] - task.target_pose) < [3e-3, 3e-3, math.radians(5)])


def test_a_trial_at_its_target_succeeds_at_once(world):
    plant, sensor = world
    task = _task_at(plant, sensor, SHIPPED.home, SHIPPED.home)
    result = _trial(plant, sensor, Constant([0.0, 0.0, 0.0]), task)
    assert result.success and result.steps == 0 and result.final_rms_m == 0.0


def test_max_steps_is_a_stop(world):
    plant, sensor = world
    task = _task_at(plant, sensor, SHIPPED.home, np.array([0.25, -0.05, 0.0]))
    result = _trial(plant, sensor, Constant([0.0, 0.0, 0.0]), task, ServoSettings(max_steps=3))
    assert result.stop == "max_steps" and result.steps == 3


def test_a_snap_stops_the_trial(world):
    plant, sensor = world
    start, target = np.array([0.231, 0.017, 0.069]), np.array([0.264, 0.031, -0.781])
    task = _task_at(plant, sensor, start, target)
    qdot = (target - start) / 0.1 / 25  # 25 steps of at most 1.3 mm / 1.9 deg
    result = _trial(plant, sensor, Constant(qdot), task)
    assert result.stop in ("snap", "no_settle") and not result.success


def test_a_plant_that_does_not_settle_stops_the_trial():
    plant = CablePlant(CableSpec.from_mapping({"settle_cap_steps": 10}))
    sensor = TruthSensor(plant, FourierFeatures(1))
    task = _task_at(plant, sensor, SHIPPED.home, np.array([0.25, -0.05, 0.0]))
    result = _trial(plant, sensor, Constant([0.01, 0.0, 0.0]), task)
    assert result.stop == "no_settle" and result.steps == 1


def test_a_lost_contour_stops_the_trial(world):
    plant, sensor = world
    task = _task_at(plant, sensor, SHIPPED.home, np.array([0.25, -0.05, 0.0]))

    class Blind:
        features = sensor.features
        reads = 0

        def read(self):
            self.reads += 1
            if self.reads > 2:
                raise SensorError("cable contour: nothing seen")
            return sensor.read()

    result = _trial(plant, Blind(), Constant([0.01, 0.0, 0.0]), task)
    assert result.stop == "lost_contour" and result.steps == 2


def test_a_bad_controller_output_is_refused(world):
    plant, sensor = world
    task = _task_at(plant, sensor, SHIPPED.home, np.array([0.25, -0.05, 0.0]))
    with pytest.raises(SensorError, match="constant"):
        _trial(plant, sensor, Constant([np.nan, 0.0, 0.0]), task)


def test_broyden_explores_then_keeps_the_secant_condition():
    """On linear features s = J r the exploration finds J exactly, and each update makes Q dr = ds."""
    true = np.arange(18.0).reshape(6, 3) / 10
    broyden = BroydenController(lambda r: true @ r, -np.ones(3), np.ones(3))
    broyden.reset(np.zeros(3))
    np.testing.assert_allclose(broyden.jacobian, true, atol=1e-12)
    assert broyden.exploration_moves == 6
    broyden.observe(np.zeros(3), np.zeros(6), 0.0)
    dr, ds = np.array([0.001, 0.0, 0.002]), np.arange(6.0) * 1e-3
    broyden.observe(dr, ds, 0.1)
    np.testing.assert_allclose(broyden.jacobian @ dr, ds, atol=1e-12)


def test_the_linear_map_is_least_squares_over_babbling():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(3, 4))
    ds = rng.normal(size=(50, 4))
    data = Babble(np.zeros((50, 3)), np.zeros((50, 4)), ds @ a.T, ds, 0)
    np.testing.assert_allclose(LinearMapController.fit(data).matrix, a, atol=1e-12)


class Probing(Constant):
    """A controller that reads the sensor itself, as Broyden's first moves and the fd oracle's probes do, and loses
    the contour there: at ``reset`` or at its ``fail_at``-th command."""

    def __init__(self, fail_at):
        super().__init__([0.01, 0.0, 0.0])
        self.fail_at, self.commands = fail_at, 0

    def reset(self, q):
        if self.fail_at == 0:
            raise SensorError("cable contour: the cable is seen in 2 pieces (occluded or cut)")

    def command(self, q, v_desired):
        self.commands += 1
        if self.commands == self.fail_at:
            raise SensorError("cable contour: the cable touches the image border (it leaves the image)")
        return self.qdot


@pytest.mark.parametrize(("fail_at", "steps"), [(0, 0), (3, 2)])
def test_a_controller_whose_own_reading_loses_the_contour_stops_the_trial(world, fail_at, steps):
    plant, sensor = world
    task = _task_at(plant, sensor, SHIPPED.home, np.array([0.25, -0.05, 0.0]))
    result = _trial(plant, sensor, Probing(fail_at), task)
    assert result.stop == "lost_contour" and result.steps == steps
    assert len(result.rms_m) == steps + 1 and np.isfinite(result.final_rms_m)  # the shapes seen before are kept
    np.testing.assert_allclose(result.poses[0], SHIPPED.home, atol=1e-12)  # a failed reset restarts at the start


def test_babbling_records_moves(world):
    plant, sensor = world
    data = babble(plant, sensor, 30, seed=0)
    assert data.dpose.shape == (30, 3) and data.dfeatures.shape == (30, 6) and data.dropped >= 0
    assert np.all(np.abs(data.dpose) <= [0.003 + 1e-12, 0.003 + 1e-12, math.radians(3) + 1e-12])
    np.testing.assert_allclose(data.pose[1:], data.pose[:-1] + data.dpose[:-1], atol=1e-12)


def test_tasks_are_drawn_by_seed(world):
    plant, sensor = world
    a, b = make_tasks(plant, sensor, 2, seed=5), make_tasks(plant, sensor, 2, seed=5)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.target_points, y.target_points)
        assert np.all((x.start >= plant.lo) & (x.start <= plant.hi))


FAR_M = 0.065  # the default shape_servo.far_min_rms_mm, m


def test_far_tasks_start_far_from_their_targets_in_the_order_of_the_random_draws(world):
    plant, sensor = world
    far = make_tasks(plant, sensor, 3, seed=1, min_start_rms_m=FAR_M)
    assert all(start_rms_m(plant, sensor, t) >= FAR_M for t in far)
    trial = _trial(plant, sensor, Constant([0.0, 0.0, 0.0]), far[0], ServoSettings(max_steps=1))
    assert trial.rms_m[0] >= FAR_M  # the loop sees the same start
    again = make_tasks(plant, sensor, 3, seed=1, min_start_rms_m=FAR_M)
    for x, y in zip(far, again):
        np.testing.assert_array_equal(x.start, y.start)
        np.testing.assert_array_equal(x.target_points, y.target_points)
    starts = random_poses(plant, 2 * 3 * DRAWS_PER_TASK, seed=1)[0::2]
    drawn_at = [int(np.flatnonzero(np.all(starts == t.start, axis=1))[0]) for t in far]
    assert drawn_at == sorted(drawn_at) and len(set(drawn_at)) == 3


def test_a_target_the_sensor_cannot_see_whole_is_passed_over_in_draw_order(world):
    """A target shape whose contour is lost (the cable crossing itself in the image) is no target: the next pair of
    the same stream takes its place, and the others are the ones drawn without it."""
    plant, sensor = world

    class BlindOnce:
        features = sensor.features
        reads = 0

        def read(self):
            self.reads += 1
            if self.reads == 1:
                raise SensorError("cable contour: the cable is seen in 2 pieces (occluded or cut)")
            return sensor.read()

    seen = make_tasks(plant, sensor, 3, seed=5)
    passed = make_tasks(plant, BlindOnce(), 2, seed=5)
    for x, y in zip(passed, seen[1:]):
        np.testing.assert_array_equal(x.start, y.start)
        np.testing.assert_array_equal(x.target_points, y.target_points)


def test_a_far_threshold_out_of_reach_is_refused_naming_the_field(world):
    plant, sensor = world
    with pytest.raises(ConfigError, match=r"only 0 of the 25 pairs drawn with seed 1 start at least shape_servo.far"):
        make_tasks(plant, sensor, 1, seed=1, min_start_rms_m=0.29)


def test_frames_are_picked_evenly_with_the_first_and_the_last():
    assert pick_frames(3, 60) == [0, 1, 2]
    picked = pick_frames(151, 60)
    assert len(picked) == 60 and picked[0] == 0 and picked[-1] == 150


@pytest.mark.render
def test_a_filmed_trial_has_a_frame_per_reading_and_makes_a_gif(world, tmp_path):
    plant, sensor = world
    task = _task_at(plant, sensor, [0.22, -0.02, 0.0], [0.232, -0.02, 0.0])
    camera = CableCamera(plant)
    try:
        filming = FilmingSensor(sensor, camera)
        result = _trial(plant, filming, Constant([0.01, 0.0, 0.0]), task, ServoSettings(max_steps=3))
    finally:
        camera.close()
    assert result.stop == "max_steps" and len(filming.frames) == len(result.rms_m) == 4
    assert filming.frames[0].shape == (320, 400, 3)
    path = save_gif(trial_frames(filming.frames, result.rms_m, camera.geometry, task.target_points), tmp_path / "t.gif")
    with Image.open(path) as gif:
        assert gif.n_frames == 4 and gif.size == (200, 160)


class Recording(Constant):
    """A Constant that records what the loop shows a learner: (q, features, time_s) and the moves carried out."""

    def __init__(self, qdot):
        super().__init__(qdot)
        self.seen, self.done = [], []

    def observe(self, q, features, time_s):
        self.seen.append((np.array(q), np.array(features), time_s))

    def carried_out(self, qdot):
        self.done.append(np.array(qdot))


def test_the_loop_shows_a_learner_the_trial_clock_and_the_moves_carried_out(world):
    """observe(q, features, time_s) at every reading, time_s = moves so far x period_s (the Learner protocol), and
    carried_out(qdot) with each command after the step limits."""
    plant, sensor = world
    plant.reset()
    at_home = sensor.read().features
    task = _task_at(plant, sensor, SHIPPED.home, np.array([0.25, -0.05, 0.0]))
    controller = Recording([0.1, -0.01, 0.0])  # x asks for 20 mm per move: clipped to 3
    result = _trial(plant, sensor, controller, task, ServoSettings(max_steps=3, period_s=0.2))
    assert [t for _, _, t in controller.seen] == pytest.approx([0.0, 0.2, 0.4, 0.6])
    np.testing.assert_allclose(controller.seen[0][1], at_home)
    np.testing.assert_allclose(controller.seen[-1][0], result.poses[-1])
    assert len(controller.done) == 3
    np.testing.assert_allclose(controller.done[0], [0.003 / 0.2, -0.01, 0.0])


@pytest.mark.render
def test_a_rolled_camera_turns_the_sensed_shape_about_the_image_centre():
    """camera_roll_deg: the truth sensor's centre line is the unrolled one turned about camera_center_m, and the
    rendered camera sees the same (within the vision's sub-millimetre error)."""
    rolled = CableSpec.from_mapping({"camera_roll_deg": 90.0})
    plain, turned = CablePlant(SHIPPED), CablePlant(rolled)
    pose = np.array([0.24, -0.04, math.radians(15)])
    plain.reset(pose)
    turned.reset(pose)
    a = TruthSensor(plain, FourierFeatures(2)).read().points_m
    b = TruthSensor(turned, FourierFeatures(2)).read().points_m
    centre = np.array(SHIPPED.camera_center_m)
    np.testing.assert_allclose(b - centre, (a - centre) @ np.array([[0.0, 1.0], [-1.0, 0.0]]), atol=1e-12)
    seen = VisionSensor(turned, FourierFeatures(2))
    try:
        assert np.sqrt(((seen.read().points_m - b) ** 2).sum(1).mean()) < 1e-3
    finally:
        seen.close()
    for p in (plain, turned):
        p.close()
