"""Tests for dmsnn.robots against hand-worked kinematics and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from dmsnn.robots import Kinematics, PlanarArm, make_robot, regularized_pinv

FULL_RANGE = [[-180.0, 180.0]]


def arm(lengths: list[float]) -> PlanarArm:
    return PlanarArm(lengths, FULL_RANGE * len(lengths))


def central_diff_jacobian(robot: PlanarArm, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for k in range(robot.n_joints):
        step = np.zeros_like(q)
        step[k] = h
        cols.append((robot.fk(q + step) - robot.fk(q - step)) / (2.0 * h))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize(
    ("q_deg", "expected"),
    [
        ((0.0, 0.0), (0.6, 0.0)),
        ((90.0, 0.0), (0.0, 0.6)),
        ((0.0, 90.0), (0.3, 0.3)),
        ((90.0, -90.0), (0.3, 0.3)),
        ((180.0, 0.0), (-0.6, 0.0)),
        # Link 2 at 135 deg cancels link 1's x.
        ((45.0, 90.0), (0.0, 0.3 * np.sqrt(2.0))),
    ],
)
def test_fk_two_link_hand_cases(q_deg: tuple[float, float], expected: tuple[float, float]) -> None:
    robot = arm([0.3, 0.3])
    np.testing.assert_allclose(robot.fk(np.deg2rad(q_deg)), expected, atol=1e-12)


def test_fk_three_link_hand_case() -> None:
    # Links 0.5, 0.3, 0.2 at absolute angles 90, 0, -90 deg:
    # (0, .5) + (.3, 0) + (0, -.2) = (.3, .3).
    robot = arm([0.5, 0.3, 0.2])
    np.testing.assert_allclose(robot.fk(np.deg2rad([90.0, -90.0, -90.0])), (0.3, 0.3), atol=1e-12)


def test_jacobian_matches_paper_closed_form() -> None:
    l1, l2 = 0.3, 0.25
    robot = arm([l1, l2])
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(20, 2)):
        t1, t12 = q[0], q[0] + q[1]
        paper = np.array(
            [
                [-l1 * np.sin(t1) - l2 * np.sin(t12), -l2 * np.sin(t12)],
                [l1 * np.cos(t1) + l2 * np.cos(t12), l2 * np.cos(t12)],
            ]
        )
        np.testing.assert_allclose(robot.jacobian(q), paper, atol=1e-14)


@pytest.mark.parametrize("lengths", [[0.3, 0.3], [0.4, 0.2, 0.1], [0.2, 0.15, 0.3, 0.1, 0.25]])
def test_jacobian_matches_finite_differences(lengths: list[float]) -> None:
    robot = arm(lengths)
    rng = np.random.default_rng(1)
    for q in rng.uniform(-np.pi, np.pi, size=(10, len(lengths))):
        jac = robot.jacobian(q)
        assert jac.shape == (2, len(lengths))
        np.testing.assert_allclose(jac, central_diff_jacobian(robot, q), atol=1e-7)


def test_fk_batch_matches_fk() -> None:
    robot = arm([0.2, 0.15, 0.3, 0.1])
    q_batch = np.random.default_rng(2).uniform(-np.pi, np.pi, size=(50, 4))
    expected = np.array([robot.fk(q) for q in q_batch])
    np.testing.assert_allclose(robot.fk_batch(q_batch), expected, atol=1e-14)
    assert robot.fk_batch(np.empty((0, 4))).shape == (0, 2)


def test_regularized_pinv_matches_pinv_away_from_singularity() -> None:
    rng = np.random.default_rng(3)
    for lengths in ([0.3, 0.3], [0.4, 0.2, 0.1]):
        robot = arm(lengths)
        for _ in range(10):
            q = rng.uniform(-np.pi, np.pi, size=len(lengths))
            q[1:] = rng.uniform(np.deg2rad(30), np.deg2rad(150), size=len(lengths) - 1)
            jac = robot.jacobian(q)
            if np.linalg.svd(jac, compute_uv=False).min() < 0.05:
                continue
            pinv = regularized_pinv(jac)
            np.testing.assert_allclose(pinv, np.linalg.pinv(jac), atol=1e-2, rtol=1e-2)
            np.testing.assert_allclose(jac @ pinv, np.eye(2), atol=1e-2)
            np.testing.assert_allclose(regularized_pinv(jac, eps=0.0), np.linalg.pinv(jac), atol=1e-10)


def test_regularized_pinv_square_case_tight() -> None:
    # Well-conditioned J: the damping error is O(eps / s_min^2).
    jac = arm([0.3, 0.3]).jacobian(np.deg2rad([20.0, 90.0]))
    pinv = regularized_pinv(jac)
    np.testing.assert_allclose(pinv, np.linalg.inv(jac), rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(jac @ pinv, np.eye(2), atol=1e-3)


def test_regularized_pinv_bounded_at_singularity() -> None:
    eps = 1e-5
    # q2 = 0: arm stretched out, J has rank 1.
    jac = arm([0.3, 0.3]).jacobian(np.array([0.4, 0.0]))
    assert np.linalg.matrix_rank(jac) == 1
    pinv = regularized_pinv(jac, eps=eps)
    assert np.all(np.isfinite(pinv))
    # Singular values of the damped inverse are s / (s^2 + eps) <= 1 / (2 sqrt(eps)).
    assert np.linalg.norm(pinv, 2) <= 1.0 / (2.0 * np.sqrt(eps)) + 1e-9
    assert pinv.shape == (2, 2)


def test_regularized_pinv_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="jac"):
        regularized_pinv(np.ones(3))
    with pytest.raises(ValueError, match="eps"):
        regularized_pinv(np.eye(2), eps=-1.0)


def test_protocol_and_properties() -> None:
    robot = PlanarArm([0.3, 0.2], [[0, 90], [30, 120]])
    assert isinstance(robot, Kinematics)
    assert robot.n_joints == 2
    assert robot.task_dim == 2
    assert robot.workspace_reach_m == pytest.approx(0.5)
    np.testing.assert_allclose(robot.joint_ranges_rad, np.deg2rad([[0, 90], [30, 120]]))
    assert "PlanarArm(" in repr(robot)
    assert "[0.3, 0.2]" in repr(robot)


def test_sample_joints_in_range() -> None:
    robot = PlanarArm([0.3, 0.2, 0.1], [[0, 90], [30, 120], [-45, -10]])
    samples = robot.sample_joints(np.random.default_rng(4), 2000)
    assert samples.shape == (2000, 3)
    lo, hi = robot.joint_ranges_rad[:, 0], robot.joint_ranges_rad[:, 1]
    assert np.all((samples >= lo) & (samples <= hi))
    assert all(robot.in_joint_range(q) for q in samples)
    # Uniform: the sample spans most of each range.
    assert np.all(samples.min(axis=0) - lo < 0.01 * (hi - lo))
    assert np.all(hi - samples.max(axis=0) < 0.01 * (hi - lo))
    assert robot.sample_joints(np.random.default_rng(4), 0).shape == (0, 3)
    with pytest.raises(ValueError, match="n must"):
        robot.sample_joints(np.random.default_rng(4), -1)


def test_in_joint_range() -> None:
    robot = PlanarArm([0.3, 0.2], [[0, 90], [30, 120]])
    assert robot.in_joint_range(np.deg2rad([0.0, 120.0]))
    assert not robot.in_joint_range(np.deg2rad([-1.0, 60.0]))
    assert not robot.in_joint_range(np.deg2rad([45.0, 121.0]))
    assert not robot.in_joint_range(np.array([np.nan, 1.0]))
    with pytest.raises(ValueError, match="q must"):
        robot.in_joint_range(np.zeros(3))


@pytest.mark.parametrize(
    ("lengths", "ranges", "field"),
    [
        ([0.3], [[0, 90]], r"link_lengths_m.*at least 2"),
        ([0.3, 0.0], [[0, 90], [0, 90]], r"link_lengths_m.*> 0"),
        ([0.3, -0.1], [[0, 90], [0, 90]], r"link_lengths_m.*> 0"),
        ([0.3, np.inf], [[0, 90], [0, 90]], r"link_lengths_m.*finite"),
        ([[0.3, 0.3]], [[0, 90], [0, 90]], r"link_lengths_m"),
        ([0.3, 0.3], [[0, 90]], r"joint_ranges_deg.*one per link"),
        ([0.3, 0.3], [[0, 90], [0, 90, 5]], r"joint_ranges_deg"),
        ([0.3, 0.3], [[0, 90], [90, 0]], r"joint_ranges_deg.*lo < hi"),
        ([0.3, 0.3], [[0, 90], [10, 10]], r"joint_ranges_deg.*lo < hi"),
        ([0.3, 0.3], [[0, 90], [-400, 0]], r"joint_ranges_deg.*\[-360, 360\]"),
        ([0.3, 0.3], [[0, np.nan], [0, 90]], r"joint_ranges_deg.*finite"),
    ],
)
def test_constructor_validation_names_field(lengths: list, ranges: list, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        PlanarArm(lengths, ranges)


@pytest.mark.parametrize(
    "q",
    [np.array([0.0, np.nan]), np.array([np.inf, 0.0]), np.zeros(3), np.zeros((1, 2))],
)
def test_fk_and_jacobian_reject_bad_q(q: np.ndarray) -> None:
    robot = arm([0.3, 0.3])
    with pytest.raises(ValueError, match=r"^q must"):
        robot.fk(q)
    with pytest.raises(ValueError, match=r"^q must"):
        robot.jacobian(q)


def test_fk_batch_rejects_bad_input() -> None:
    robot = arm([0.3, 0.3])
    with pytest.raises(ValueError, match="q_batch"):
        robot.fk_batch(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="q_batch"):
        robot.fk_batch(np.array([[0.0, np.nan]]))


def test_make_robot_round_trip() -> None:
    section = {
        "kind": "planar",
        "link_lengths_m": [0.3, 0.3],
        "joint_ranges_deg": [[0, 90], [30, 120]],
    }
    robot = make_robot(section)
    assert isinstance(robot, PlanarArm)
    assert isinstance(robot, Kinematics)
    np.testing.assert_allclose(robot.link_lengths_m, [0.3, 0.3])
    np.testing.assert_allclose(robot.joint_ranges_deg, [[0, 90], [30, 120]])
    np.testing.assert_allclose(robot.fk(np.deg2rad([0.0, 90.0])), (0.3, 0.3), atol=1e-12)
    assert section == {
        "kind": "planar",
        "link_lengths_m": [0.3, 0.3],
        "joint_ranges_deg": [[0, 90], [30, 120]],
    }


@pytest.mark.parametrize("section", [{"kind": "ur5"}, {}, {"kind": ["planar"]}])
def test_make_robot_unknown_kind(section: dict) -> None:
    with pytest.raises(ValueError, match=r"robot\.kind.*'planar'"):
        make_robot(section)


def test_make_robot_missing_and_unknown_keys() -> None:
    with pytest.raises(ValueError, match=r"robot\.joint_ranges_deg"):
        make_robot({"kind": "planar", "link_lengths_m": [0.3, 0.3]})
    with pytest.raises(ValueError, match=r"robot\.colour"):
        make_robot(
            {
                "kind": "planar",
                "link_lengths_m": [0.3, 0.3],
                "joint_ranges_deg": [[0, 90]] * 2,
                "colour": "red",
            }
        )
