"""Servo loop and controllers: analytic ground truth, bad readings, unreachable targets, no hangs."""

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control import LinearMapController, PinvController, ServoReport, ServoSettings, servo_trial, trial_pairs
from dmsnn.errors import ConfigError, SensorError, WorkspaceError
from dmsnn.robots import PlanarArm
from dmsnn.worlds import run_protocol


@pytest.fixture
def arm():
    return PlanarArm([0.3, 0.3], [[0, 90], [30, 120]])


def test_pinv_goes_straight(arm):
    full = run_protocol(arm, PinvController(arm), ServoSettings(), n_targets=5, repeats=1, seed=3)
    assert full.summary()["success_rate"] == 1.0
    # straight where the straight line stays in the joint ranges (one of these 5 would leave them: held at a limit)
    rep = ServoReport("pinv", [t for t in full.trials if not t.touched_limit]).summary()
    assert rep["n_trials"] == 4
    assert rep["e_mean_mm"] < 1.0  # resolved-rate control with the true Jacobian tracks the line
    assert rep["direction_error_deg"] < 0.5
    assert rep["xi"] < 1e-3
    assert all(e < 1.0 for e in rep["final_error_mm"])


def test_gain_schedule_caps_speed(arm):
    q0, xd = trial_pairs(arm, 1, 0)[0]
    t = servo_trial(arm, PinvController(arm), q0, xd, ServoSettings(max_speed_m_s=0.05))
    speeds = np.linalg.norm(t.v_desired, axis=1)
    assert speeds.max() <= 0.05 + 1e-12
    dist = np.linalg.norm(t.target_x - t.path[:-1], axis=1)
    np.testing.assert_allclose(speeds, np.minimum(0.05, 2.0 * dist))


class _Zero:
    name = "zero"

    def reset(self, q):
        pass

    def command(self, q, v):
        return np.zeros(2)


class _Broken(_Zero):
    name = "broken"

    def command(self, q, v):
        return np.array([np.nan, 0.0])


def test_stuck_controller_is_flagged_not_hung(arm):
    q0, xd = trial_pairs(arm, 1, 0)[0]
    t = servo_trial(arm, _Zero(), q0, xd, ServoSettings(max_steps=25))
    assert not t.success and t.steps == 25 and len(t.path) == 26


def test_non_finite_command_and_readings(arm):
    q0, xd = trial_pairs(arm, 1, 0)[0]
    with pytest.raises(SensorError, match="non-finite joint velocity"):
        servo_trial(arm, _Broken(), q0, xd, ServoSettings())
    with pytest.raises(SensorError, match="q contains NaN"):
        PinvController(arm).command(np.array([np.nan, 0.5]), np.zeros(2))
    with pytest.raises(SensorError, match="v_desired contains NaN or inf"):
        LinearMapController(np.eye(2)).command(np.zeros(2), np.array([np.inf, 0.0]))
    with pytest.raises(SensorError, match="target must be 2 finite numbers"):
        servo_trial(arm, PinvController(arm), q0, np.array([np.nan, 0.1]), ServoSettings())


def test_unreachable_target(arm):
    with pytest.raises(WorkspaceError, match="reach is 0.6000 m"):
        servo_trial(arm, PinvController(arm), np.zeros(2), np.array([0.7, 0.1]), ServoSettings())


def test_settings_defaults_are_the_config_defaults():
    """The protocols' defaults (taken from the declared settings) and ``from_config`` of the default config agree:
    each field reads the key it converts (ms to s, mm to m)."""
    from dmsnn.control.visual_servo import VisualServoSettings

    cfg = load_config(None)
    assert ServoSettings() == ServoSettings.from_config(cfg)
    assert VisualServoSettings() == VisualServoSettings.from_config(cfg)


def test_line_pull_points_back_to_the_segment():
    from dmsnn.control.gain_schedule import line_pull

    a, b = np.array([0.0, 0.0, 0.0]), np.array([0.2, 0.0, 0.0])
    assert np.array_equal(line_pull([0.1, 0.0, 0.0], a, b, 10.0), np.zeros(3))  # on the segment: nothing
    np.testing.assert_allclose(line_pull([0.05, 0.01, -0.02], a, b, 10.0), [0.0, -0.1, 0.2])  # perpendicular
    np.testing.assert_allclose(line_pull([0.3, 0.01, 0.0], a, b, 2.0), [-0.2, -0.02, 0.0])  # past the goal: to it
    np.testing.assert_allclose(line_pull([0.1, 0.0, 0.0], a, a, 1.0), [-0.1, 0.0, 0.0])  # a point segment


def test_line_pull_straightens_paths_held_at_a_limit():
    """A redundant arm (3 links, 2-D task): pinv(J) slides along a joint limit and leaves the line; pulling back to
    the line lets the free joints take over, so the path error falls, and trials untouched by the pull term's
    absence (zero deviation) stay as they were."""
    arm = PlanarArm([0.25, 0.2, 0.15], [[0, 60], [30, 90], [20, 80]])
    plain, pulled = (
        run_protocol(arm, PinvController(arm), ServoSettings(path_gain_per_s=k, integral_gain_per_s=0.0), 15, 1, seed=5)
        for k in (0.0, 10.0)
    )
    held = [k for k, t in enumerate(plain.trials) if t.touched_limit]
    assert held, "the protocol must hold pinv(J) at a limit somewhere for this test to mean anything"
    assert pulled.summary()["success_rate"] >= plain.summary()["success_rate"]
    dev = [(plain.trials[k].max_deviation_m, pulled.trials[k].max_deviation_m) for k in held]
    assert sum(p for _, p in dev) < 0.5 * sum(d for d, _ in dev)


def test_auto_loop_gains_pull_only_an_arm_with_spare_joints():
    """ "auto" (the default): the line pull and shortfall integral for an arm with more joints than task dimensions,
    the paper's loop (0, 0) for the others; numbers are taken as given. The auto loop on a redundant arm is the
    loop with those gains, trial for trial."""
    from dmsnn.config import AUTO_LOOP_GAINS_PER_S

    paper_arm = PlanarArm([0.3, 0.3], [[0, 90], [30, 120]])
    redundant = PlanarArm([0.25, 0.2, 0.15], [[0, 60], [30, 90], [20, 80]])
    assert ServoSettings().loop_gains(paper_arm) == (0.0, 0.0)
    assert ServoSettings().loop_gains(redundant) == AUTO_LOOP_GAINS_PER_S == (10.0, 2.0)
    assert ServoSettings(path_gain_per_s=3.0).loop_gains(paper_arm) == (3.0, 0.0)
    assert ServoSettings(integral_gain_per_s=0.0).loop_gains(redundant) == (10.0, 0.0)
    auto, given = (
        run_protocol(redundant, PinvController(redundant), settings, 4, 1, seed=5)
        for settings in (ServoSettings(), ServoSettings(path_gain_per_s=10.0, integral_gain_per_s=2.0))
    )
    for a, g in zip(auto.trials, given.trials):
        np.testing.assert_array_equal(a.path, g.path)
    with pytest.raises(ConfigError, match=r"servo.path_gain_per_s must be one of \['auto'\] or a number"):
        load_config(None, ["servo.path_gain_per_s=-1"])


def test_shortfall_integral_raises_the_command_until_the_sensed_velocity_is_the_one_asked_for():
    from dmsnn.control.gain_schedule import ShortfallIntegral

    v_d = np.array([0.0, 0.0, -0.003])  # 3 mm/s asked; the plant delivers a tenth of each command
    s = ShortfallIntegral(2.0, 0.1, 3)
    for _ in range(4000):  # time constant 1 / (2/s * 0.1) = 5 s = 250 periods
        command = v_d + s.correction
        s.add(command, 0.1 * command, 0.02)
    np.testing.assert_allclose(0.1 * (v_d + s.correction), v_d, rtol=1e-6)  # sensed = asked
    stuck = ShortfallIntegral(2.0, 0.1, 3)
    for _ in range(5000):  # the arm cannot move at all: the correction stops at the cap, no wind-up
        stuck.add(v_d + stuck.correction, np.zeros(3), 0.02)
    assert np.linalg.norm(stuck.correction) == pytest.approx(0.1)


class Weak:
    """pinv(J) delivering a third of each command (a map whose gain is too low)."""

    name = "weak"

    def __init__(self, arm):
        self.inner = PinvController(arm)

    def reset(self, q):
        self.inner.reset(q)

    def command(self, q, v):
        return 0.3 * self.inner.command(q, v)


def test_the_shortfall_integral_speeds_up_a_weak_map(arm):
    pairs = trial_pairs(arm, 5, 1)
    plain = [servo_trial(arm, Weak(arm), q, x, ServoSettings()) for q, x in pairs]
    fixed = [servo_trial(arm, Weak(arm), q, x, ServoSettings(integral_gain_per_s=2.0)) for q, x in pairs]
    assert all(t.success for t in plain + fixed)
    assert sum(t.steps for t in fixed) < 0.7 * sum(t.steps for t in plain), [
        (a.steps, b.steps) for a, b in zip(plain, fixed)
    ]
