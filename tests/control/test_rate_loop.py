"""The servo loop on the wall clock (dmsnn.control.rate): deadlines counted, a late command replaced by a stop, the
trial stopped past the miss limit, the figures in the servo JSON; bad settings refused naming the field.

Timing: the clock's own logic is tested on a fake clock (exact); the loops run on the real clock only with a
controller that sleeps three periods per command, which misses on any machine."""

from __future__ import annotations

import json
import re
import time

import numpy as np
import pytest
from doubles import JOINTS, RANGES_DEG, KinematicArm, KinematicUR3

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.control.controllers import PinvController
from dmsnn.control.rate import LoopClock, RateSettings, StepTimes, loop_summary
from dmsnn.control.servo import ServoSettings, servo_trial
from dmsnn.control.visual_servo import VisualServoSettings, visual_servo_trial
from dmsnn.errors import ConfigError
from dmsnn.hardware import URArm
from dmsnn.robots import PlanarArm
from dmsnn.sensing import CameraIntrinsics, Frame, Observation

RATE_HZ = 50.0
PERIOD_S = 1.0 / RATE_HZ
LIMIT = RateSettings(RATE_HZ, max_miss_fraction=0.2, miss_window=10)  # the 3rd miss in 10 steps stops a trial


class FakeClock:
    """A clock that moves only when told to (``advance``) or slept on (``sleep``: recorded)."""

    def __init__(self) -> None:
        self.t = 0.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.t += s


def _steps(clock: LoopClock, fake: FakeClock, compute_s: list[float]) -> list[bool]:
    on_time = []
    for c in compute_s:
        clock.begin()
        fake.t += c
        on_time.append(clock.ready())
        if clock.stop_reason:
            break
        clock.sleep_to_tick()
    return on_time


def test_an_on_time_step_sleeps_to_the_next_tick_and_a_late_one_is_a_miss():
    fake = FakeClock()
    clock = LoopClock(RateSettings(RATE_HZ, 1.0, 10), clock=fake, sleep=fake.sleep)
    assert _steps(clock, fake, [0.005, 0.030, 0.005]) == [True, False, True]
    # 15 ms to the first tick; the late step ended at 50 ms: its next tick is 60 ms, the one at 40 ms is not made up
    assert fake.slept == pytest.approx([0.015, 0.010, 0.015])
    assert clock.times.compute_s == pytest.approx([0.005, 0.030, 0.005])
    assert clock.times.missed == [False, True, False]
    assert clock.times.wall_s == pytest.approx(0.080)  # 3 steps: ticks 0, 20 and 60 ms, the last one due at 80 ms
    assert clock.stop_reason == ""


def test_free_running_never_sleeps_nor_misses():
    fake = FakeClock()
    clock = LoopClock(RateSettings(0.0), clock=fake, sleep=fake.sleep)
    assert _steps(clock, fake, [0.5, 2.0]) == [True, True]
    assert fake.slept == [] and clock.times.wall_s == pytest.approx(2.5)


def test_more_misses_in_the_window_than_the_fraction_allows_stop_the_trial_with_the_reason():
    fake = FakeClock()
    clock = LoopClock(LIMIT, clock=fake, sleep=fake.sleep)
    on_time = _steps(clock, fake, [0.03, 0.001, 0.03, 0.001, 0.03, 0.001])
    assert on_time == [False, True, False, True, False]  # the 3rd miss (3 > 0.2 x 10) stopped it
    assert clock.stop_reason == (
        "deadline: 3 of the last 5 steps missed the 20 ms period of 50 Hz, more than servo.max_miss_fraction = 0.2 "
        "of servo.miss_window = 10; the arm was stopped"
    )


def test_misses_that_leave_the_window_no_longer_count():
    fake = FakeClock()
    clock = LoopClock(RateSettings(RATE_HZ, 0.4, 3), clock=fake, sleep=fake.sleep)  # 2 misses within 3 steps stop
    on_time = _steps(clock, fake, [0.03, 0.001, 0.001, 0.03, 0.001, 0.001, 0.03, 0.03])
    assert on_time == [False, True, True, False, True, True, False, False]
    assert clock.stop_reason.startswith("deadline: 2 of the last 3 steps missed")


def test_loop_summary_reports_percentiles_misses_and_the_achieved_rate():
    a = StepTimes([0.001, 0.002, 0.003], [False, False, True], 0.06)
    b = StepTimes([0.004], [False], 0.02, "deadline: ...")
    s = loop_summary([a, b], RATE_HZ)
    assert s["steps"] == 4 and s["missed_deadlines"] == 1 and s["missed_fraction"] == 0.25
    assert s["compute_ms_max"] == pytest.approx(4.0) and s["compute_ms_p50"] == pytest.approx(2.5)
    assert s["achieved_rate_hz"] == pytest.approx(50.0)
    assert s["deadline_stops"] == 1 and s["stop_reasons"] == ["deadline: ..."]


class SlowPinv(PinvController):
    """pinv(J), three periods late with every command."""

    def command(self, q, v_desired):
        time.sleep(3 * PERIOD_S)
        return super().command(q, v_desired)


def test_a_controller_slower_than_the_period_is_held_still_and_stopped_in_the_kinematic_world():
    robot = PlanarArm([0.3, 0.3], [[0.0, 90.0], [30.0, 120.0]])
    q0 = np.deg2rad([20.0, 60.0])
    settings = ServoSettings(period_s=PERIOD_S, rate=LIMIT)
    trial = servo_trial(robot, SlowPinv(robot), q0, robot.fk(np.deg2rad([60.0, 90.0])), settings)
    assert trial.loop.missed == [True, True, True] and trial.steps == 3
    np.testing.assert_array_equal(trial.path, np.repeat(trial.path[:1], 4, axis=0))  # never moved
    assert not trial.success and trial.loop.stop_reason.startswith("deadline: 3 of the last 3 steps missed")
    assert min(trial.loop.compute_s) >= 3 * PERIOD_S


def test_an_on_time_controller_misses_nothing_and_runs_at_the_rate():
    robot = PlanarArm([0.3, 0.3], [[0.0, 90.0], [30.0, 120.0]])
    q0 = np.deg2rad([20.0, 60.0])
    settings = ServoSettings(period_s=0.01, max_steps=20, rate=RateSettings(100.0, 1.0, 10))
    trial = servo_trial(robot, PinvController(robot), q0, robot.fk(np.deg2rad([60.0, 90.0])), settings)
    assert trial.steps == 20 and len(trial.loop.missed) == 20
    # it slept to every tick: never faster than the rate (to the rounding of the clock's seconds since boot, ~1e-11 s)
    assert trial.loop.wall_s >= 20 * 0.01 - 1e-9


# --- the real arm: URArm on the fake UR host ------------------------------------------------------------------


class StillCamera:
    """Frames stamped by the UR double's clock; with :class:`FixedTracker`, a marker that never reaches the target."""

    intrinsics = CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)

    def __init__(self, double) -> None:
        self.double = double

    def capture(self) -> Frame:
        return Frame(None, None, self.intrinsics, self.double.t)


class FixedTracker:
    def detect(self, frame: Frame) -> Observation:
        return Observation(10.0, 10.0, 1.0, StillCamera.intrinsics.back_project(10.0, 10.0, 1.0), frame.time_s)


@pytest.mark.hardware
def test_on_a_ur_late_commands_never_reach_the_arm_it_is_stopped_and_the_trial_ends_past_the_limit():
    double = KinematicUR3(np.deg2rad([0.0, -135.0, -20.0, 135.0, -90.0, 0.0]))
    robot = PlanarArm([0.3, 0.3, 0.1], [[-180.0, 180.0]] * 3)
    opts = {"control": double, "receive": double, "clock": double.clock, "sleep": double.sleep}
    target = Observation(30.0, 20.0, 1.0, StillCamera.intrinsics.back_project(30.0, 20.0, 1.0), float("nan"))
    settings = VisualServoSettings(period_s=PERIOD_S, max_time_s=1.0, rate=LIMIT)
    q_before = double.q.copy()
    with URArm("ur3.test", JOINTS, max_joint_speed_rad_s=0.5, joint_ranges_deg=RANGES_DEG, **opts) as arm:
        ctrl = SlowPinv(robot, jacobian=lambda q: np.eye(2, 3))
        trial = visual_servo_trial(arm, StillCamera(double), FixedTracker(), ctrl, target, settings, realtime_arm=True)
    assert trial.loop.missed == [True, True, True]
    assert double.count("speedJ") == 0  # no late command was sent
    assert double.count("speedStop") >= 3  # each miss stopped the arm
    np.testing.assert_array_equal(double.q, q_before)  # held still
    assert not trial.success and trial.loop.stop_reason.startswith("deadline: 3 of the last 3 steps missed")


def test_on_the_clock_a_frame_no_newer_than_the_last_one_used_is_refused_not_reused():
    arm = KinematicArm([0.0, 0.0])

    class FrozenCamera(StillCamera):  # a camera slower than the loop: the same frame again
        def capture(self) -> Frame:
            return Frame(None, None, self.intrinsics, 0.0)

    target = Observation(30.0, 20.0, 1.0, StillCamera.intrinsics.back_project(30.0, 20.0, 1.0), float("nan"))
    settings = VisualServoSettings(period_s=0.005, max_time_s=1.0, rate=RateSettings(200.0, 1.0, 10))
    robot = PlanarArm([0.3, 0.3], [[-180.0, 180.0]] * 2)
    ctrl = PinvController(robot, jacobian=lambda q: np.eye(2))
    trial = visual_servo_trial(arm, FrozenCamera(arm), FixedTracker(), ctrl, target, settings)
    assert len(arm.sent) == 1  # the first frame only
    assert trial.lost and "is no newer than the one the last step used" in trial.lost_reason
    assert "slower than servo.rate_hz = 200 Hz" in trial.lost_reason


# --- the command line and the settings -----------------------------------------------------------------------


def test_servo_json_reports_the_deadline_figures(model_file, tmp_path):
    out = tmp_path / "s.json"
    argv = ["servo", str(model_file), "--controller", "pinv", "--targets", "1", "--repeats", "1", "--rate", "100"]
    assert main([*argv, "--json", str(out)]) == 0
    loop = json.loads(out.read_text())["loop"]
    assert loop["rate_hz"] == 100.0 and loop["steps"] > 0
    for key in ("compute_ms_p50", "compute_ms_p99", "compute_ms_max", "missed_fraction", "achieved_rate_hz"):
        assert np.isfinite(loop[key]), key
    assert 0 <= loop["missed_deadlines"] <= loop["steps"]
    assert loop["compute_ms_p50"] <= loop["compute_ms_p99"] <= loop["compute_ms_max"]
    assert loop["achieved_rate_hz"] <= 100.0 + 1e-6  # it slept to the ticks


@pytest.mark.parametrize(
    ("flags", "match"),
    [
        (["--rate", "-5"], r"--rate must be a number in \[0.0, 10000.0\], got -5.0"),
        (["--sensor-delay-ms", "-1"], r"--sensor-delay-ms must be a number in \[0.0, 10000.0\], got -1.0"),
        (["--sensor-jitter-ms", "nan"], r"--sensor-jitter-ms must be a number in \[0.0, 10000.0\], got nan"),
    ],
)
def test_bad_loop_flags_are_refused_naming_the_flag_and_the_range(model_file, flags, match, capsys):
    assert main(["servo", str(model_file), "--targets", "1", *flags]) == 2
    err = capsys.readouterr().err
    assert re.search(match, err), err


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("servo.rate_hz=-1", r"servo.rate_hz must be a number in \[0.0, 10000.0\], got -1"),
        ("servo.max_miss_fraction=1.5", r"servo.max_miss_fraction must be a number in \[0.0, 1.0\], got 1.5"),
        ("servo.max_miss_fraction=-0.1", r"servo.max_miss_fraction must be a number in \[0.0, 1.0\], got -0.1"),
        ("servo.miss_window=0", r"servo.miss_window must be an integer in \[1, 100000\], got 0"),
    ],
)
def test_bad_loop_settings_are_refused_naming_the_field_and_the_range(override, match):
    with pytest.raises(ConfigError, match=match):
        load_config("planar2dof", [override])


def test_the_loop_period_is_the_rate_s_when_one_is_set():
    assert ServoSettings.from_config(load_config("planar2dof")).period_s == pytest.approx(0.02)
    cfg = load_config("planar2dof", ["servo.rate_hz=125"])
    assert ServoSettings.from_config(cfg).period_s == pytest.approx(0.008)
    assert VisualServoSettings.from_config(cfg).period_s == pytest.approx(0.008)
    assert ServoSettings.from_config(cfg).rate == RateSettings(125.0, 0.2, 50)


def test_the_cable_world_refuses_the_loop_flags():
    from dmsnn.errors import DmsnnError
    from dmsnn.worlds import ServoRequest

    ServoRequest(targets=1, seed=0).refuse_loop_flags("cable")  # none given: nothing to refuse
    with pytest.raises(DmsnnError, match="--rate, --sensor-delay-ms and --sensor-jitter-ms apply to the kinematic"):
        ServoRequest(targets=1, seed=0, loop={"rate_hz": 30.0}).refuse_loop_flags("cable")
