"""Training data: the paper's scheme and motor babbling, checked against the robot's own kinematics."""

import numpy as np
import pytest

from dmsnn.robots import PlanarArm
from dmsnn.training import babbling_samples, paper_samples
from dmsnn.training.datasets import Samples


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


def test_sample_generation_shows_progress_when_asked(capsys):
    from dmsnn.robots import PlanarArm
    from dmsnn.training.datasets import babbling_samples, paper_samples

    arm = PlanarArm([0.3, 0.3], [[0, 90], [30, 120]])
    a = paper_samples(arm, 50, np.random.default_rng(0), progress=True)
    assert "samples" in capsys.readouterr().err
    b = paper_samples(arm, 50, np.random.default_rng(0))
    np.testing.assert_array_equal(a.thetadot, b.thetadot)  # the bar changes nothing
    assert capsys.readouterr().err == ""
    babbling_samples(arm, 30, np.random.default_rng(0), progress=True)
    assert "babbling" in capsys.readouterr().err
