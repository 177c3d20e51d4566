"""servo.joint_ranges ("held" / "free", the paper's) and servo.limit_escape = "resolve" (docs/layouts.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.control import PinvController, ServoSettings, servo_trial, trial_pairs
from dmsnn.control.limit_slide import LimitSlide, resolve_on_free_joints
from dmsnn.errors import ConfigError
from dmsnn.robots import PlanarArm
from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.worlds import make_controller

RANGES_DEG = [[0.0, 90.0], [30.0, 120.0]]  # the paper's arm


@dataclass(frozen=True)
class LinearArm:
    """x = J q: a linear 'arm' whose Jacobian is the constant ``matrix`` (m per rad), joints in [-1, 1] rad."""

    matrix: np.ndarray

    @property
    def n_joints(self) -> int:
        return self.matrix.shape[1]

    @property
    def task_dim(self) -> int:
        return self.matrix.shape[0]

    @property
    def joint_ranges_rad(self) -> np.ndarray:
        return np.array([[-1.0, 1.0]] * self.n_joints)

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.matrix @ q

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return self.matrix

    def sample_joints(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(-1.0, 1.0, (n, self.n_joints))

    def in_joint_range(self, q: np.ndarray) -> bool:
        return bool(np.all(np.abs(q) <= 1.0))


J3 = np.array([[0.3, 0.1, -0.2], [0.05, 0.25, 0.15]])  # 2-D task, 3 joints


def test_the_resolve_is_the_least_squares_solution_of_the_free_joints():
    v = np.array([0.04, -0.07])
    held = np.array([False, True, False])
    out = resolve_on_free_joints(np.array([1.0, 2.0, 3.0]), v, J3, held)
    truth, *_ = np.linalg.lstsq(J3[:, [0, 2]], v, rcond=None)  # ground truth: the free columns alone
    assert out[1] == 0.0
    np.testing.assert_allclose(out[[0, 2]], truth, rtol=1e-3)
    np.testing.assert_allclose(J3 @ out, v, rtol=1e-3)  # two free joints still reach any 2-D velocity
    np.testing.assert_array_equal(resolve_on_free_joints(np.ones(3), v, J3, np.ones(3, bool)), np.zeros(3))


def test_the_sensed_jacobian_becomes_exact_and_resolves_as_pinv_would():
    """On a linear arm, Broyden's estimate is exact along the last step: after a mixed step and then each joint
    moved alone (as in a period where the others are held) it is J itself; with joint 1 at its limit the
    re-solved command is pinv's command for the other two joints."""
    slide = LimitSlide(3, 2)
    mixed = np.array([0.01, -0.02, 0.005])
    slide.observe(mixed, J3 @ mixed)
    np.testing.assert_allclose(slide.jacobian @ mixed, J3 @ mixed, atol=1e-12)
    for dq in np.diag([0.01, -0.02, 0.005]):
        slide.observe(dq, J3 @ dq)
    np.testing.assert_allclose(slide.jacobian, J3, atol=1e-12)
    v = np.array([-0.05, 0.02])
    held = np.array([True, False, False])
    pinv_free = PinvController(LinearArm(J3[:, 1:])).command(np.zeros(2), v)
    np.testing.assert_allclose(slide.command(np.array([-5.0, 1.0, 1.0]), v, held)[1:], pinv_free, rtol=1e-9)


def test_an_unmeasured_free_joint_keeps_the_controllers_command():
    slide = LimitSlide(2, 2)
    qdot = np.array([-1.0, 0.5])
    np.testing.assert_array_equal(slide.command(qdot, np.array([0.1, 0.0]), np.array([True, False])), qdot)


# ---------------------------------------------------------------- in the servo loop


@pytest.fixture
def arm():
    return PlanarArm([0.3, 0.3], RANGES_DEG)


class ConstantCommand:
    """A controller that always commands ``qdot`` (rad/s)."""

    name = "constant"

    def __init__(self, qdot: list[float]) -> None:
        self.qdot = np.array(qdot)

    def reset(self, q: np.ndarray) -> None:
        pass

    def command(self, q: np.ndarray, v_desired: np.ndarray) -> np.ndarray:
        return self.qdot


def test_free_joints_pass_their_ranges_held_joints_stop(arm):
    """Joint 1 driven at -1 rad/s from 5 deg for 20 periods of 20 ms: held, it stops at 0 deg; free (the paper's
    test), it ends at 5 deg - 0.4 rad, outside its range, and the trial is not refused for it."""
    q0 = np.deg2rad([5.0, 60.0])
    target = arm.fk(np.deg2rad([45.0, 60.0]))
    ends = {}
    for ranges in ("held", "free"):
        t = servo_trial(arm, ConstantCommand([-1.0, 0.0]), q0, target, ServoSettings(max_steps=20, joint_ranges=ranges))
        ends[ranges] = t
    np.testing.assert_allclose(ends["held"].path[-1], arm.fk(np.deg2rad([0.0, 60.0])), atol=1e-12)
    assert ends["held"].clipped_steps == 16  # 5 deg at 0.02 rad per period: the 5th period reaches 0
    np.testing.assert_allclose(ends["free"].path[-1], arm.fk(q0 + [-0.4, 0.0]), atol=1e-12)
    assert ends["free"].clipped_steps == 0 and not ends["free"].ended_outside
    with pytest.raises(ConfigError, match="servo.joint_ranges"):
        load_config("planar2dof", ["servo.joint_ranges=loose"])


def test_a_free_joint_trial_succeeds_past_a_range_when_it_reaches_the_target(arm):
    """The paper's protocol counts a trial by the final error alone: pinv to a target whose straight line
    leaves the ranges ends at the target with joints free."""
    q0, target = trial_pairs(arm, 15, 100)[0]
    t = servo_trial(arm, PinvController(arm), q0, target, ServoSettings(joint_ranges="free"))
    assert t.success and t.final_error_m < 1e-3


def test_end_to_end_the_resolve_frees_a_trapped_trial():
    """Training seed 0, servo seed 300, target 3 (a design seed, not a reported one): the paper's layout ends
    some 380 mm short of the target with joint 1 held at 0 deg; with limit_escape = "resolve" it reaches it."""
    model = train(load_settings("planar2dof", ["training.seed=0"])).model
    q0, target = trial_pairs(model.robot, 15, 300)[3]
    finals = {}
    for escape in ("none", "resolve"):
        s = ServoSettings.from_config(model.settings.replace("servo.limit_escape", escape).to_dict())
        finals[escape] = servo_trial(model.robot, make_controller(model), q0, target, s)
    assert not finals["none"].success and finals["none"].final_error_m > 0.3 and finals["none"].touched_limit
    assert finals["resolve"].success and finals["resolve"].touched_limit


def test_broyden_update_is_exact_along_the_step_and_unchanged_across_it() -> None:
    from dmsnn.control.broyden import broyden_update

    rng = np.random.default_rng(4)
    jac, step, seen = rng.normal(size=(6, 3)), rng.normal(size=3), rng.normal(size=6)
    new = broyden_update(jac, step, seen)
    np.testing.assert_allclose(new @ step, seen, atol=1e-12)
    across = np.cross(step, rng.normal(size=3))  # orthogonal to the step
    np.testing.assert_allclose(new @ across, jac @ across, atol=1e-12)
