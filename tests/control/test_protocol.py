"""The one protocol runner (control/protocol.py) and its two worlds: the order trials run in, the kinematic world
equal to the servo loop itself, and the camera world's start motion and GIF frames (on the doubles of
tests/doubles.py, no simulator)."""

from __future__ import annotations

import numpy as np
import pytest
from doubles import KinematicArm, PlaneCamera

from dmsnn.control import (
    LinearMapController,
    PinvController,
    ServoSettings,
    Trials,
    run_targets,
    servo_trial,
    trial_pairs,
)
from dmsnn.control.visual_servo import VisualServoSettings
from dmsnn.robots import PlanarArm
from dmsnn.worlds import CameraTrials, KinematicTrials, ServoTask, run_protocol


class Recorder:
    """A world that records what it was asked to run."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, str, int]] = []

    def trial(self, name, controller, task, index):
        self.calls.append((name, task, index))
        return (name, task)


def test_controllers_run_one_after_another_over_the_tasks_in_order():
    world = Recorder()
    assert isinstance(world, Trials)
    seen = []
    out = run_targets(
        world, {"a": None, "b": None}, ["t0", "t1"], repeats=2, on_trial=lambda n, k, t: seen.append((n, k))
    )
    order = [("a", "t0", 0), ("a", "t1", 1), ("a", "t0", 0), ("a", "t1", 1)]
    assert world.calls == order + [("b", t, k) for _, t, k in order]
    assert seen == [(n, k) for n, _, k in world.calls]
    assert out == {"a": [("a", t) for _, t, _ in order], "b": [("b", t) for _, t, _ in order]}


@pytest.fixture(scope="module")
def arm() -> PlanarArm:
    return PlanarArm([0.3, 0.25], [[-30.0, 120.0], [10.0, 150.0]])


def test_the_kinematic_world_is_the_servo_loop(arm):
    settings = ServoSettings(max_steps=200)
    pairs = trial_pairs(arm, 3, seed=4)
    trials = run_targets(KinematicTrials(arm, settings), {"pinv": PinvController(arm)}, pairs)["pinv"]
    for k, ((q0, xd), t) in enumerate(zip(pairs, trials)):
        direct = servo_trial(arm, PinvController(arm), q0, xd, settings, target_index=k)
        assert t.target_index == k and t.success == direct.success and t.steps == direct.steps
        np.testing.assert_array_equal(t.path, direct.path)
    report = run_protocol(arm, PinvController(arm), settings, 3, 2, seed=4)
    assert [t.target_index for t in report.trials] == [0, 1, 2, 0, 1, 2]
    np.testing.assert_array_equal(report.trials[4].path, trials[1].path)


def test_the_camera_world_goes_to_each_start_and_films_one_trial(arm):
    body = KinematicArm(np.deg2rad([40.0, 60.0]))
    cam = PlaneCamera(arm, body)
    starts: list[np.ndarray] = []

    def go_to(q):
        starts.append(np.array(q))
        body.q = np.array(q, dtype=float)

    settings = VisualServoSettings(max_time_s=5.0, filter_lambda=1.0, success_px=0.5)
    world = CameraTrials(body, cam, cam, settings, arm.joint_ranges_rad, go_to, gif_of="pinv", gif_stride=2)
    q_a, q_b = np.deg2rad([50.0, 70.0]), np.deg2rad([60.0, 50.0])
    tasks = [ServoTask(q_a, cam.observe(q_b)), ServoTask(None, cam.observe(q_a))]
    jac = LinearMapController(np.zeros((2, 2)))  # moves nothing: its trials time out where they start
    out = run_targets(world, {"pinv": PinvController(arm), "still": jac}, tasks)
    assert len(starts) == 2 and all(np.array_equal(s, q_a) for s in starts)  # the second task starts where it is
    first, second = out["pinv"]
    assert first.success and second.success
    assert len(first.frames) == len(range(0, len(first.times_s), 2)) > 0 and second.frames == []
    assert all(t.frames == [] for t in out["still"]) and not out["still"][0].success
