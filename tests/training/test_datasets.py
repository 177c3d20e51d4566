"""Training data: the paper's scheme and motor babbling, checked against the robot's own kinematics."""

import io
import sys

import numpy as np
import pytest

from dmsnn.robots import PlanarArm
from dmsnn.settings_tree import load_settings
from dmsnn.training import babbling_samples, paper_samples
from dmsnn.training.datasets import Samples, draw_postures


@pytest.fixture
def arm():
    return PlanarArm([0.3, 0.3], [[0, 90], [30, 120]])


def test_paper_samples_invert_the_jacobian(arm):
    s = paper_samples(arm, 200, np.random.default_rng(0), speed_m_s=1.0)
    np.testing.assert_allclose(np.linalg.norm(s.xdot, axis=1), 1.0)
    for q, x, qd in zip(s.theta, s.xdot, s.thetadot):
        assert arm.in_joint_range(q)
        jac = arm.jacobian(q)
        smin2 = np.linalg.svd(jac, compute_uv=False).min() ** 2
        # damped least squares leaves a residual of at most eps / (sigma_min^2 + eps) of |xdot|
        assert np.linalg.norm(jac @ qd - x) <= 1e-5 / (smin2 + 1e-5) + 1e-12
    angles = np.arctan2(s.xdot[:, 1], s.xdot[:, 0])
    assert np.histogram(angles, bins=4, range=(-np.pi, np.pi))[0].min() > 30  # directions cover the circle


def test_paper_samples_seeded(arm):
    a = paper_samples(arm, 10, np.random.default_rng(5))
    b = paper_samples(arm, 10, np.random.default_rng(5))
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.thetadot, b.thetadot)


def test_babbling_moves_linearly_in_joint_space(arm):
    rate = 25.0
    s = babbling_samples(arm, 500, np.random.default_rng(1), kappa_range_rad_s=(0.2, 1.0), sample_rate_hz=rate)
    assert len(s) == 500
    assert all(arm.in_joint_range(q) for q in s.theta)
    speeds = np.linalg.norm(s.thetadot, axis=1)
    assert speeds.max() <= 1.0 + 1e-9
    # consecutive samples follow theta_{k+1} = theta_k + omega_k / rate
    np.testing.assert_allclose(s.theta[1:], s.theta[:-1] + s.thetadot[:-1] / rate, atol=1e-12)
    # the camera-like xdot (finite difference) agrees with J(theta) omega to first order
    jv = np.array([arm.jacobian(q) @ w for q, w in zip(s.theta, s.thetadot)])
    assert np.median(np.linalg.norm(s.xdot - jv, axis=1) / np.linalg.norm(jv, axis=1)) < 0.05


def test_samples_reject_non_finite():
    with pytest.raises(ValueError, match="xdot contains NaN"):
        Samples(np.zeros((2, 2)), np.array([[0.0, np.nan], [0.0, 0.0]]), np.zeros((2, 2)))


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def test_sample_generation_shows_progress_on_a_terminal_when_asked(monkeypatch, capsys):
    arm = PlanarArm([0.3, 0.3], [[0, 90], [30, 120]])
    a = paper_samples(arm, 50, np.random.default_rng(0), progress=True)
    assert capsys.readouterr().err == ""  # not a terminal (a log file, a pipe): no bar, whose redraws it would keep
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    b = paper_samples(arm, 50, np.random.default_rng(0), progress=True)
    assert "samples" in terminal.getvalue()
    np.testing.assert_array_equal(a.thetadot, b.thetadot)  # the bar changes nothing
    c = paper_samples(arm, 50, np.random.default_rng(0))
    np.testing.assert_array_equal(a.thetadot, c.thetadot)
    babbling_samples(arm, 30, np.random.default_rng(0), progress=True)
    assert "babbling" in terminal.getvalue()
    shown = terminal.getvalue()
    babbling_samples(arm, 30, np.random.default_rng(0))
    assert terminal.getvalue() == shown  # progress=False: none, even on a terminal


def test_progress_is_shown_in_a_jupyter_kernel(monkeypatch, capsys):
    """A kernel's stderr is no terminal to Python, but the notebook shows it live."""
    monkeypatch.setitem(sys.modules, "ipykernel", sys.modules[__name__])
    paper_samples(PlanarArm([0.3, 0.3], [[0, 90], [30, 120]]), 50, np.random.default_rng(0), progress=True)
    assert "samples" in capsys.readouterr().err


def test_an_edge_margin_puts_a_share_of_each_joint_on_its_limits(arm):
    """Drawn over the range widened by m at both ends and clipped: every angle in range, a share 2m / (1 + 2m) of
    each joint's draws exactly on a limit, the rest uniform inside; m = 0 is the robot's own uniform draws."""
    lo, hi = arm.joint_ranges_rad[:, 0], arm.joint_ranges_rad[:, 1]
    np.testing.assert_array_equal(
        draw_postures(arm, np.random.default_rng(3), 50), arm.sample_joints(np.random.default_rng(3), 50)
    )
    q = draw_postures(arm, np.random.default_rng(3), 20000, edge_margin=0.2)
    assert np.all((q >= lo) & (q <= hi))
    on_limit = (q == lo) | (q == hi)
    np.testing.assert_allclose(on_limit.mean(axis=0), 0.4 / 1.4, atol=0.01)
    inside = (q[:, 0][~on_limit[:, 0]] - lo[0]) / (hi[0] - lo[0])
    assert np.histogram(inside, bins=5, range=(0, 1))[0].min() > 0.18 * inside.size
    with pytest.raises(ValueError, match="edge_margin"):
        draw_postures(arm, np.random.default_rng(3), 5, edge_margin=1.5)


def test_paper_samples_and_babbling_take_the_edge_margin(arm):
    s = paper_samples(arm, 2000, np.random.default_rng(0), edge_margin=0.2)
    lo, hi = arm.joint_ranges_rad[:, 0], arm.joint_ranges_rad[:, 1]
    assert ((s.theta == lo) | (s.theta == hi)).mean() > 0.2
    for q, x, qd in zip(s.theta[:50], s.xdot[:50], s.thetadot[:50]):  # theta_dot = J# xdot, as without a margin
        smin2 = np.linalg.svd(arm.jacobian(q), compute_uv=False).min() ** 2
        assert np.linalg.norm(arm.jacobian(q) @ qd - x) <= 1e-5 / (smin2 + 1e-5) + 1e-12
    b = babbling_samples(arm, 3000, np.random.default_rng(1), edge_margin=0.3)
    assert all(arm.in_joint_range(q) for q in b.theta)
    assert ((b.theta == lo) | (b.theta == hi)).any(axis=1).mean() > 0.05  # targets on a limit are reached


def test_the_training_data_follows_the_layouts_edge_margin():
    """make_samples draws the postures as the configured layout asks: the centres code of a 6-joint arm puts some on
    the limits, the paper's layout on the paper's arm none."""
    from dmsnn.config import load_config
    from dmsnn.robots import make_robot
    from dmsnn.training.trainer import make_samples

    for preset, wanted in (("ur5e-kinematic", True), ("planar2dof", False)):
        cfg = load_config(preset)
        robot = make_robot(cfg["robot"])
        s = make_samples(load_settings(cfg), robot, 300, np.random.default_rng(0))
        lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
        assert ((s.theta == lo) | (s.theta == hi)).any() == wanted, preset
