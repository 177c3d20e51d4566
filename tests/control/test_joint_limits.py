"""Joint ranges in the servo loops: a command that would take a joint past its range stops it at the limit."""

from __future__ import annotations

import numpy as np
import pytest
from doubles import KinematicArm, PlaneCamera
from hypothesis import given, settings
from hypothesis import strategies as st

from dmsnn.config import load_config
from dmsnn.control import (
    LinearMapController,
    PinvController,
    ServoReport,
    ServoSettings,
    clip_to_ranges,
    servo_trial,
    trial_pairs,
)
from dmsnn.control.visual_servo import VisualServoSettings, summarize, visual_servo_trial
from dmsnn.errors import WorkspaceError
from dmsnn.robots import PlanarArm, make_robot
from dmsnn.sensing import Observation
from dmsnn.worlds import run_protocol

RANGES_DEG = [[0.0, 90.0], [30.0, 120.0]]  # the paper's arm


@pytest.fixture
def arm():
    return PlanarArm([0.3, 0.3], RANGES_DEG)


# ---------------------------------------------------------------- the clipping itself


def test_clipping_at_both_ends_is_exact():
    ranges = np.array([[-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0]])
    q = np.array([0.75, -0.75, 0.0])
    qdot = np.array([2.0, -2.0, 0.5])
    q_new, applied, hit = clip_to_ranges(q, qdot, 0.25, ranges)
    np.testing.assert_array_equal(q_new, [1.0, -1.0, 0.125])  # 0.75 + 0.5 stops at 1; -0.75 - 0.5 at -1
    np.testing.assert_array_equal(applied, [1.0, -1.0, 0.5])  # the velocity that does just that in 0.25 s
    np.testing.assert_array_equal(hit, [True, True, False])
    np.testing.assert_array_equal(q + applied * 0.25, q_new)


def test_a_command_that_stays_inside_is_passed_on_untouched():
    ranges = np.deg2rad(RANGES_DEG)
    q, qdot = np.deg2rad([45.0, 75.0]), np.array([0.3, -0.2])
    q_new, applied, hit = clip_to_ranges(q, qdot, 0.02, ranges)
    assert applied is qdot and not hit.any()
    np.testing.assert_array_equal(q_new, q + qdot * 0.02)  # bit for bit the unclipped step


def test_a_joint_beyond_its_range_keeps_its_angle_or_moves_back_in():
    ranges = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    q = np.array([1.5, -1.5])  # both beyond a limit
    q_new, applied, hit = clip_to_ranges(q, np.array([2.0, -2.0]), 0.25, ranges)  # further out: held
    np.testing.assert_array_equal(q_new, q)
    np.testing.assert_array_equal(applied, [0.0, 0.0])
    np.testing.assert_array_equal(hit, [True, True])
    q_new, applied, hit = clip_to_ranges(q, np.array([-2.0, 2.0]), 0.25, ranges)  # back in: carried out
    np.testing.assert_array_equal(q_new, [1.0, -1.0])
    np.testing.assert_array_equal(applied, [-2.0, 2.0])
    assert not hit.any()
    q_new, applied, hit = clip_to_ranges(q, np.array([-12.0, 0.0]), 0.25, ranges)  # through the range: stops at lo
    np.testing.assert_array_equal(q_new, [-1.0, -1.5])
    np.testing.assert_array_equal(applied, [-10.0, 0.0])
    np.testing.assert_array_equal(hit, [True, False])


@settings(max_examples=200, deadline=None)
@given(
    q=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    qdot=st.lists(st.floats(-50.0, 50.0), min_size=3, max_size=3),
    period=st.floats(1e-3, 0.5),
)
def test_from_inside_the_step_lands_inside_along_the_command(q, qdot, period):
    ranges = np.array([[-1.0, 1.0], [-0.5, 0.25], [-1.0, -0.25]])
    q = np.clip(np.array(q), ranges[:, 0], ranges[:, 1])
    qdot = np.array(qdot)
    q_new, applied, hit = clip_to_ranges(q, qdot, period, ranges)
    assert np.all((q_new >= ranges[:, 0]) & (q_new <= ranges[:, 1]))
    np.testing.assert_allclose(q + applied * period, q_new, rtol=0, atol=1e-12)
    assert np.all(np.abs(applied) <= np.abs(qdot) + 1e-9) and np.all(applied * qdot >= 0)  # never faster, never back
    np.testing.assert_array_equal(applied[~hit], qdot[~hit])
    np.testing.assert_array_equal(q_new[hit], np.where(qdot[hit] > 0, ranges[hit, 1], ranges[hit, 0]))


# ---------------------------------------------------------------- the kinematic servo loop


class Push:
    """A constant joint-velocity command (rad/s), whatever the target; records what its Learner side observes."""

    name = "push"

    def __init__(self, qdot) -> None:
        self.qdot = np.array(qdot, dtype=float)
        self.observed: list[np.ndarray] = []

    def reset(self, q) -> None:
        pass

    def command(self, q, v):
        return self.qdot.copy()

    def observe(self, q, x, time_s) -> None:
        self.observed.append(np.array(q))


def test_a_joint_pushed_past_its_range_stops_there_and_the_trial_records_it(arm):
    ctrl = Push([1.0, 0.0])  # joint 1 up at 1 rad/s: 0.02 rad per period, from 80 deg to its 90 deg limit
    q0 = np.deg2rad([80.0, 60.0])
    xd = arm.fk(np.deg2rad([10.0, 100.0]))  # far away: the trial runs all its periods
    t = servo_trial(arm, ctrl, q0, xd, ServoSettings(max_steps=50))
    free = int(np.floor(np.deg2rad(10.0) / 0.02))  # 8 whole periods fit below the limit; every later one is clipped
    assert free == 8 and t.steps == 50 and t.clipped_steps == 50 - free
    assert t.touched_limit and not t.ended_outside and not t.success
    q_end = np.array([np.pi / 2, np.deg2rad(60.0)])
    np.testing.assert_array_equal(t.path[-1], arm.fk(q_end))  # stopped exactly at the limit
    q8 = q0 + free * np.array([0.02, 0.0])
    np.testing.assert_allclose(t.path[free], arm.fk(q8), rtol=0, atol=1e-15)
    # the achieved velocity is the applied one: the partial step into the limit, then nothing
    np.testing.assert_allclose(t.v_achieved[free], arm.jacobian(q8) @ [(np.pi / 2 - q8[0]) / 0.02, 0.0], atol=1e-12)
    np.testing.assert_array_equal(t.v_achieved[free + 1 :], 0.0)
    before = [arm.jacobian(q0 + k * np.array([0.02, 0.0])) @ ctrl.qdot for k in range(free)]
    np.testing.assert_allclose(t.v_achieved[:free], before, atol=1e-15)  # the command as given, while inside
    # the online learner's view is the clipped motion: joint 1 never seen beyond its limit, and held there
    seen = np.array(ctrl.observed)
    assert seen[:, 0].max() == np.pi / 2 and np.all(seen[free + 1 :, 0] == np.pi / 2)
    rep = ServoReport("push", [t, servo_trial(arm, Push([0.0, 0.0]), q0, xd, ServoSettings(max_steps=5))])
    assert rep.summary()["clipped_trial_fraction"] == 0.5


def test_the_lower_limit_holds_too(arm):
    q0 = np.deg2rad([45.0, 35.0])
    t = servo_trial(arm, Push([0.0, -1.0]), q0, arm.fk(np.deg2rad([80.0, 100.0])), ServoSettings(max_steps=20))
    np.testing.assert_array_equal(t.path[-1], arm.fk(np.array([q0[0], np.deg2rad(30.0)])))
    assert t.clipped_steps == 20 - int(np.floor(np.deg2rad(5.0) / 0.02)) == 16


def test_a_start_outside_the_ranges_is_refused_naming_the_joint(arm):
    xd = arm.fk(np.deg2rad([45.0, 75.0]))
    with pytest.raises(WorkspaceError, match=r"joint 2 at 130\.0 deg is outside \[30, 120\] deg"):
        servo_trial(arm, PinvController(arm), np.deg2rad([45.0, 130.0]), xd, ServoSettings())
    with pytest.raises(WorkspaceError, match=r"joint 1 at -5\.0 deg is outside \[0, 90\] deg; joint 2 at 20\.0"):
        servo_trial(arm, PinvController(arm), np.deg2rad([-5.0, 20.0]), xd, ServoSettings())
    servo_trial(arm, PinvController(arm), np.deg2rad([90.0, 30.0]), xd, ServoSettings(max_steps=1))  # closed ranges
    ur3 = make_robot(load_config("ur3-planar")["robot"])  # joints 2-4 of the UR3: named as the UR numbers them
    q = np.deg2rad([-135.0, 10.0, 135.0])
    with pytest.raises(WorkspaceError, match=r"joint 3 at 10\.0 deg is outside \[-45, 0\] deg"):
        servo_trial(ur3, PinvController(ur3), q, ur3.fk(np.deg2rad([-135.0, -20.0, 135.0])), ServoSettings())


class Recording:
    """Wraps a controller and keeps every posture it is asked about."""

    def __init__(self, inner) -> None:
        self.inner, self.name, self.qs = inner, inner.name, []

    def reset(self, q) -> None:
        self.inner.reset(q)

    def command(self, q, v):
        self.qs.append(np.array(q))
        return self.inner.command(q, v)


@pytest.mark.parametrize("kind", ["pinv", "linear"])
def test_a_target_out_of_the_ranges_reach_never_takes_a_joint_outside(arm, kind):
    """Within the arm's reach from the base (0.6 m) but only with joint 1 at 120 deg: the loop holds the ranges."""
    xd = arm.fk(np.deg2rad([120.0, 60.0]))
    assert np.linalg.norm(xd) < arm.workspace_reach_m
    mid = np.linalg.pinv(arm.jacobian(np.deg2rad([45.0, 75.0])))  # the Jacobian inverse at mid-range, for every q
    inner = PinvController(arm) if kind == "pinv" else LinearMapController(mid)
    ctrl = Recording(inner)
    t = servo_trial(arm, ctrl, np.deg2rad([60.0, 60.0]), xd, ServoSettings(max_steps=400))
    qs = np.array(ctrl.qs)
    lo, hi = arm.joint_ranges_rad.T
    assert np.all((qs >= lo) & (qs <= hi))  # exactly: a clipped joint sits on its limit
    assert not t.success and not t.ended_outside and t.touched_limit and t.clipped_steps > 0
    assert t.final_error_m > 0.05
    assert np.any(qs[:, 0] == hi[0]) or np.any(qs == lo)  # it pressed against a limit
    # without limits the same command sequence would have left the range: joint 1 had to pass 90 deg
    free = Recording(PinvController(PlanarArm([0.3, 0.3], [[-360, 360], [-360, 360]])))
    wide = servo_trial(free.inner.robot, free, np.deg2rad([60.0, 60.0]), xd, ServoSettings(max_steps=400))
    if kind == "pinv":
        assert wide.success and np.array(free.qs)[:, 0].max() > hi[0]


def test_trials_that_touch_no_limit_are_bit_for_bit_those_of_unlimited_joints(arm):
    wide = PlanarArm([0.3, 0.3], [[-360, 360], [-360, 360]])
    settings_ = ServoSettings()
    untouched = 0
    for q0, xd in trial_pairs(arm, 15, 100):
        t = servo_trial(arm, PinvController(arm), q0, xd, settings_)
        if t.clipped_steps:
            continue
        untouched += 1
        w = servo_trial(wide, PinvController(wide), q0, xd, settings_)
        for a, b in [(t.path, w.path), (t.v_desired, w.v_desired), (t.v_achieved, w.v_achieved)]:
            np.testing.assert_array_equal(a, b)
        assert (t.success, t.final_error_m, t.steps) == (w.success, w.final_error_m, w.steps)
    assert untouched >= 10


def test_the_protocol_reports_the_fraction_of_trials_that_touched_a_limit(arm):
    rep = run_protocol(arm, PinvController(arm), ServoSettings(), n_targets=15, repeats=1, seed=100)
    s = rep.summary()
    touched = [t.clipped_steps > 0 for t in rep.trials]
    assert s["clipped_trial_fraction"] == sum(touched) / 15
    assert 0 < s["clipped_trial_fraction"] < 1  # the default protocol's straight lines leave the ranges now and then
    assert not any(t.ended_outside for t in rep.trials)


# ---------------------------------------------------------------- the visual loop


def _visual(robot, q0, q_target, ranges, max_time_s=10.0):
    arm = KinematicArm(q0)
    cam = PlaneCamera(robot, arm)
    settings_ = VisualServoSettings(max_time_s=max_time_s, filter_lambda=1.0)
    trial = visual_servo_trial(
        arm, cam, cam, PinvController(robot), cam.observe(q_target), settings_, joint_ranges_rad=ranges
    )
    return trial, arm


def test_the_visual_loop_clips_at_the_ranges_too(arm):
    ranges = arm.joint_ranges_rad
    q0, q_target = np.deg2rad([75.0, 60.0]), np.deg2rad([105.0, 60.0])  # joint 1 would have to pass 90 deg
    free, free_arm = _visual(arm, q0, q_target, None)
    assert free.success and free.clipped_steps == 0 and max(q[0] for q in free_arm.seen) > np.deg2rad(100.0)
    trial, held = _visual(arm, q0, q_target, ranges)
    seen = np.array(held.seen)
    assert seen[:, 0].max() <= ranges[0, 1] + 1e-12  # never past 90 deg (to rounding of q + v T)
    assert abs(held.q[0] - np.pi / 2) < 1e-12  # pressed against it at the end
    assert np.all((seen[:, 1] >= ranges[1, 0]) & (seen[:, 1] <= ranges[1, 1]))
    assert not trial.success and trial.clipped_steps > 0 and not trial.ended_outside and not trial.started_outside
    sent = np.array(held.sent)
    at_limit = seen[: len(sent), 0] >= ranges[0, 1]  # the reads that preceded each command
    assert np.all(sent[at_limit, 0] <= 0.0)  # at the limit joint 1 is never driven further out
    s = summarize([free, trial], spatial=False)
    assert s["clipped_trial_fraction"] == 0.5 and s["n_ended_outside"] == 0 and s["success_rate"] == 0.5


def test_a_visual_start_outside_is_recorded_and_only_a_trial_ending_inside_succeeds(arm):
    ranges = arm.joint_ranges_rad
    q_out = np.deg2rad([92.0, 60.0])  # 2 deg past joint 1's limit: a stop's overshoot
    stay, _ = _visual(arm, q_out, q_out, ranges)  # the marker is on its target from the first frame
    assert stay.started_outside and stay.ended_outside and not stay.success and stay.clipped_steps == 0
    unlimited, _ = _visual(arm, q_out, q_out, None)
    assert unlimited.success and not unlimited.started_outside  # what it was without ranges
    back, held = _visual(arm, q_out, np.deg2rad([70.0, 60.0]), ranges)  # the target lies back inside: moved in
    assert back.started_outside and not back.ended_outside and back.success
    assert held.q[0] < np.pi / 2
    nudged, _ = _visual(arm, np.deg2rad([90.3, 60.0]), np.deg2rad([90.3, 60.0]), ranges)  # within the tolerance
    assert not nudged.started_outside and not nudged.ended_outside and nudged.success


def test_the_ur3_protocol_gives_the_loop_the_tasks_joint_ranges(monkeypatch):
    """``run_trials`` (``dmsnn servo`` / ``reproduce ur3-*`` on any arm) servos with the config's joint ranges."""
    from dmsnn.worlds.camera import servo_protocol
    from dmsnn.worlds.camera import world as camera_world

    cfg = load_config("ur3-planar")
    given: list = []

    def fake_trial(*args, joint_ranges_rad=None, **kwargs):
        given.append(joint_ranges_rad)
        return servo_protocol.VisualTrial(np.zeros(1), np.zeros((1, 2)), np.zeros(1), True, False, 0.0, (0.0, 0.0))

    monkeypatch.setattr(camera_world, "visual_servo_trial", fake_trial)
    tasks = [servo_protocol.ServoTask(None, Observation(1.0, 2.0, 0.5, np.zeros(3), 0.0))] * 2
    servo_protocol.run_trials(cfg, KinematicArm(np.zeros(3)), None, {"a": None}, tasks, progress=False)
    assert len(given) == 2
    for r in given:
        np.testing.assert_array_equal(np.rad2deg(r), [[-180.0, -90.0], [-45.0, 0.0], [90.0, 180.0]])


def test_direction_metrics_leave_out_the_periods_a_limit_held():
    """A trial pushed into a limit for some periods: the summary's direction error and xi come from the free periods
    only (a limit, not the controller, sets the direction while it holds), and say what share was left out."""
    from dmsnn.control.servo import ServoReport, Trial

    vd = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    va = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])  # the last two: 90 deg off, held at a limit
    clipped = np.array([False, False, True, True])
    path = np.zeros((5, 2))
    t = Trial(0, np.zeros(2), np.zeros(2), path, vd, va, True, 0.0, 4, clipped)
    s = ServoReport("x", [t]).summary()
    assert s["direction_error_deg"] == pytest.approx(0.0, abs=1e-9)
    assert s["clipped_period_fraction"] == pytest.approx(0.5) and s["clipped_trial_fraction"] == 1.0
    free = Trial(0, np.zeros(2), np.zeros(2), path, vd, va, True, 0.0, 4, np.zeros(4, dtype=bool))
    assert ServoReport("x", [free]).summary()["direction_error_deg"] == pytest.approx(45.0)
