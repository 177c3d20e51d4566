"""Sensor latency (dmsnn.sensing.latency and the ``sensor_latency`` world wrapper): the controller senses exactly
the set number of periods late, jitter is seeded and in order, the camera's frames come late with their own
timestamps; bad settings are refused naming the field and the range."""

from __future__ import annotations

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control.controllers import PinvController
from dmsnn.control.gain_schedule import approach_velocity
from dmsnn.control.servo import ServoSettings
from dmsnn.errors import ConfigError
from dmsnn.robots import PlanarArm
from dmsnn.sensing import CameraIntrinsics, Frame
from dmsnn.sensing.latency import DelayedCamera, DelayLine, Latency, delay_steps
from dmsnn.worlds import KinematicTrials
from dmsnn.worlds.perturbations import SensorLatency, check_perturbation, perturb

PERIOD_S = 0.02


@pytest.mark.parametrize(("delay_ms", "steps"), [(0, 0), (20, 1), (33, 2), (40, 2), (66, 4), (100, 5)])
def test_a_delay_is_the_least_whole_number_of_periods_at_least_that_long(delay_ms, steps):
    assert delay_steps(delay_ms, PERIOD_S) == steps


def test_a_fixed_delay_delivers_the_sample_of_exactly_that_many_periods_ago():
    line = DelayLine(Latency(60.0), PERIOD_S)  # 3 periods
    seen = [line.push(k) for k in range(10)]
    assert seen == [0, 0, 0, 0, 1, 2, 3, 4, 5, 6]  # before sample 0 is 3 periods old: sample 0 (the start)
    line.reset()
    assert [line.push(k) for k in range(100, 105)] == [100, 100, 100, 100, 101]  # a new trial forgets the old one


def test_jitter_is_seeded_bounded_and_delivers_in_order():
    def run(seed):
        line = DelayLine(Latency(50.0, 30.0, seed), PERIOD_S)  # 20 to 80 ms: 1 to 4 periods
        return [line.push(k) for k in range(200)], list(line.delays)

    seen, delays = run(7)
    assert (seen, delays) == run(7) and seen != run(8)[0]
    assert set(delays) <= {1, 2, 3, 4} and len(set(delays)) > 1
    assert all(b >= a for a, b in zip(seen, seen[1:]))  # never an older sample than the last one
    assert all(k - 4 <= s <= k - 1 for k, s in enumerate(seen) if k >= 4)


class RecordingPinv(PinvController):
    """pinv(J), keeping every desired velocity it was asked for."""

    def __init__(self, robot):
        super().__init__(robot)
        self.asked: list[np.ndarray] = []

    def command(self, q, v_desired):
        self.asked.append(np.array(v_desired))
        return super().command(q, v_desired)


@pytest.mark.parametrize("periods", [0, 1, 3, 5])
def test_the_wrapper_makes_the_kinematic_controller_sense_exactly_the_set_number_of_periods_late(periods):
    robot = PlanarArm([0.3, 0.3], [[0.0, 90.0], [30.0, 120.0]])
    settings = ServoSettings(period_s=PERIOD_S, max_steps=60, path_gain_per_s=0.0, integral_gain_per_s=0.0)
    world = perturb(
        KinematicTrials(robot, settings),
        [{"wrapper": "sensor_latency", "delay_ms": 1e3 * PERIOD_S * periods, "jitter_ms": 0.0, "seed": 0}],
    )
    ctrl = RecordingPinv(robot)
    target = robot.fk(np.deg2rad([60.0, 90.0]))
    trial = world.trial("pinv", ctrl, (np.deg2rad([20.0, 60.0]), target), 0)
    sensed = [trial.path[max(k - periods, 0)] for k in range(len(ctrl.asked))]  # the true path, that late
    expected = [approach_velocity(target - x, settings.max_speed_m_s, settings.gain_per_s) for x in sensed]
    np.testing.assert_allclose(ctrl.asked, expected, rtol=0, atol=1e-15)


def test_the_loop_stops_on_what_it_senses_and_success_is_judged_on_the_true_position():
    robot = PlanarArm([0.3, 0.3], [[0.0, 90.0], [30.0, 120.0]])
    settings = ServoSettings(period_s=PERIOD_S)
    task = (np.deg2rad([20.0, 60.0]), robot.fk(np.deg2rad([60.0, 90.0])))
    prompt = KinematicTrials(robot, settings).trial("pinv", PinvController(robot), task, 0)
    late = SensorLatency(KinematicTrials(robot, settings), 100.0).trial("pinv", PinvController(robot), task, 0)
    assert prompt.success and late.success and late.steps != prompt.steps
    assert late.final_error_m < settings.success_m
    # it stopped when the position of 5 periods ago was within the radius (the arm, approaching, is nearer)
    assert np.linalg.norm(task[1] - late.path[late.steps - 5]) < settings.success_m


class Clocked:
    intrinsics = CameraIntrinsics(8, 6, 5.0, 5.0, 3.5, 2.5)

    def __init__(self) -> None:
        self.t = 0.0

    def capture(self) -> Frame:
        self.t += PERIOD_S
        return Frame(None, None, self.intrinsics, self.t)


def test_a_delayed_camera_returns_the_frame_of_that_many_captures_ago_with_its_own_timestamp():
    camera = Clocked()
    delayed = DelayedCamera(camera, DelayLine(Latency(40.0), PERIOD_S))
    times = [delayed.capture().time_s for _ in range(6)]
    np.testing.assert_allclose(times, np.array([1, 1, 1, 2, 3, 4]) * PERIOD_S)
    assert delayed.intrinsics is Clocked.intrinsics  # the camera's own attributes pass through


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"delay_ms": -1.0, "jitter_ms": 0.0, "seed": 0}, r"sensor_latency.delay_ms must be a finite number in \[0, "),
        ({"delay_ms": 10.0, "jitter_ms": float("inf"), "seed": 0}, r"sensor_latency.jitter_ms must be a finite"),
        ({"delay_ms": 10.0, "jitter_ms": 0.0, "seed": -3}, r"sensor_latency.seed must be an integer in \[0, "),
        ({"delay_ms": 10.0}, r"takes exactly the fields \['delay_ms', 'jitter_ms', 'seed'\]"),
    ],
)
def test_bad_wrapper_fields_are_refused_naming_the_field(fields, match):
    with pytest.raises(ConfigError, match=match):
        check_perturbation({"wrapper": "sensor_latency", **fields}, load_config("planar2dof"), "case")


def test_the_wrapper_is_refused_on_the_cable_world():
    with pytest.raises(ConfigError, match="needs the kinematic or the camera world"):
        spec = {"wrapper": "sensor_latency", "delay_ms": 10.0, "jitter_ms": 0.0, "seed": 0}
        check_perturbation(spec, load_config("cable-shape"), "case")


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("servo.sensor_delay_ms=-33", r"servo.sensor_delay_ms must be a number in \[0.0, 10000.0\], got -33"),
        ("servo.sensor_jitter_ms=20000", r"servo.sensor_jitter_ms must be a number in \[0.0, 10000.0\]"),
    ],
)
def test_bad_latency_settings_are_refused_naming_the_field(override, match):
    with pytest.raises(ConfigError, match=match):
        load_config("planar2dof", [override])


def test_the_settings_delay_the_protocol_as_the_wrapper_does(model_file):
    from dmsnn.control.servo import trial_pairs
    from dmsnn.modelio import load_model
    from dmsnn.worlds import servo_report

    model = load_model(model_file)
    keys = {"targets": 2, "repeats": 1}
    late = servo_report(model, "pinv", {**keys, "sensor_delay_ms": 100.0})
    world = SensorLatency(KinematicTrials(model.robot, ServoSettings.from_config(model.settings.to_dict())), 100.0)
    tasks = trial_pairs(model.robot, 2, model.settings.get("servo.seed"))
    direct = [world.trial("pinv", PinvController(model.robot), t, k) for k, t in enumerate(tasks)]
    for a, b in zip(late.trials, direct):
        np.testing.assert_array_equal(a.path, b.path)
    prompt = servo_report(model, "pinv", keys)
    assert [t.steps for t in prompt.trials] != [t.steps for t in late.trials]
