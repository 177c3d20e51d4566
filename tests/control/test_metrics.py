"""Tests for dmsnn.control.metrics against hand-worked values and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmsnn.control.metrics import (
    algorithm2_max_deviation,
    direction_error_deg,
    e_mean_sigma,
    segment_max_deviation,
    straight_reference,
    xi,
)


def algorithm2_loops(path: np.ndarray, reference: np.ndarray) -> float:
    """Literal transcription of the paper's Algorithm 2 inner loops (one trial)."""
    e_j = 0.0
    for c in path:
        e_k = math.dist(c, reference[0])
        for omega in reference[1:]:
            e_ij = math.dist(c, omega)
            if e_ij <= e_k:  # noqa: PLR1730 - kept as written in the paper
                e_k = e_ij
        if e_k >= e_j:  # noqa: PLR1730
            e_j = e_k
    return e_j


HAND_PATH = np.array([(0.0, 0.0), (1.0, 1.0), (2.0, 0.5), (3.0, 0.0)])


def test_algorithm2_hand_case() -> None:
    # Reference x = 0, 0.5, ..., 3 on y = 0. Nearest distances per path point:
    # (0,0) -> 0; (1,1) -> |(1,1)-(1,0)| = 1; (2,0.5) -> |(2,.5)-(2,0)| = 0.5;
    # (3,0) -> 0. Maximum over the path: 1.0.
    reference = np.column_stack([np.arange(0.0, 3.01, 0.5), np.zeros(7)])
    assert algorithm2_max_deviation(HAND_PATH, reference) == 1.0
    assert segment_max_deviation(HAND_PATH, np.zeros(2), np.array([3.0, 0.0])) == 1.0


def test_algorithm2_hand_case_coarse_reference() -> None:
    # Reference only at x = 0 and 3: (1,1) -> sqrt(2); (2,.5) -> sqrt(1.25);
    # maximum sqrt(2).
    reference = np.array([(0.0, 0.0), (3.0, 0.0)])
    assert algorithm2_max_deviation(HAND_PATH, reference) == pytest.approx(math.sqrt(2.0), abs=1e-15)


def test_algorithm2_equals_loops_and_chunks() -> None:
    rng = np.random.default_rng(5)
    path = rng.normal(size=(37, 3))
    reference = rng.normal(size=(23, 3))
    assert algorithm2_max_deviation(path, reference) == pytest.approx(algorithm2_loops(path, reference), rel=1e-14)
    # Large enough to need several chunks.
    big_path = rng.normal(size=(3000, 2))
    big_ref = rng.normal(size=(2500, 2))
    chunked = algorithm2_max_deviation(big_path, big_ref)
    direct = np.sqrt(((big_path[:, None] - big_ref[None]) ** 2).sum(-1)).min(1).max()
    assert chunked == pytest.approx(direct, rel=1e-14)


def test_algorithm2_edge_cases() -> None:
    assert algorithm2_max_deviation(np.empty((0, 2)), np.zeros((1, 2))) == 0.0
    with pytest.raises(ValueError, match="reference"):
        algorithm2_max_deviation(HAND_PATH, np.empty((0, 2)))
    with pytest.raises(ValueError, match="dimension"):
        algorithm2_max_deviation(HAND_PATH, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="path"):
        algorithm2_max_deviation(np.array([[np.nan, 0.0]]), np.zeros((1, 2)))


def test_straight_reference() -> None:
    start, goal = np.array([0.1, -0.2]), np.array([0.4, 0.2])  # length 0.5 m
    ref = straight_reference(start, goal, spacing_m=0.1)
    assert ref.shape == (6, 2)
    np.testing.assert_array_equal(ref[0], start)
    np.testing.assert_allclose(ref[-1], goal, atol=1e-15)
    gaps = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    np.testing.assert_allclose(gaps, 0.1, rtol=1e-12)
    dense = straight_reference(start, goal)
    assert np.linalg.norm(np.diff(dense, axis=0), axis=1).max() <= 1e-4 * (1 + 1e-12)
    assert segment_max_deviation(dense, start, goal) < 1e-15
    assert straight_reference(start, start).shape == (1, 2)
    with pytest.raises(ValueError, match="spacing_m"):
        straight_reference(start, goal, spacing_m=0.0)


def test_segment_max_deviation_hand_cases() -> None:
    start, goal = np.array([0.0, 0.0]), np.array([3.0, 0.0])
    # Beyond the ends the distance is to the end point: (-3,4) -> 5, (4,1) -> sqrt(2).
    assert segment_max_deviation(np.array([(-3.0, 4.0)]), start, goal) == pytest.approx(5.0)
    assert segment_max_deviation(np.array([(4.0, 1.0)]), start, goal) == pytest.approx(math.sqrt(2))
    # Degenerate segment: distance to the point.
    assert segment_max_deviation(np.array([(3.0, 4.0)]), start, start) == pytest.approx(5.0)
    assert segment_max_deviation(np.empty((0, 2)), start, goal) == 0.0


def test_algorithm2_dense_reference_approaches_segment() -> None:
    rng = np.random.default_rng(6)
    spacing = 1e-3
    for _ in range(20):
        start, goal = rng.uniform(-0.5, 0.5, size=(2, 2))
        t = np.sort(rng.uniform(-0.1, 1.1, size=40))
        path = start + t[:, None] * (goal - start) + rng.normal(scale=0.02, size=(40, 2))
        exact = segment_max_deviation(path, start, goal)
        approx = algorithm2_max_deviation(path, straight_reference(start, goal, spacing))
        assert exact - 1e-12 <= approx <= exact + spacing / 2


def test_e_mean_sigma_hand_numbers() -> None:
    # deltas 1, 2, 3, 4 mm: mean 2.5 mm; squared deviations 2.25+.25+.25+2.25 = 5,
    # sigma = sqrt(5 / (4 - 1)) mm.
    deltas = [1e-3, 2e-3, 3e-3, 4e-3]
    e_mean, sigma = e_mean_sigma(deltas)
    assert e_mean == pytest.approx(2.5e-3, rel=1e-14)
    assert sigma == pytest.approx(math.sqrt(5.0 / 3.0) * 1e-3, rel=1e-14)
    rng = np.random.default_rng(7)
    values = rng.uniform(0, 0.01, size=75)
    e_mean, sigma = e_mean_sigma(values.tolist())
    assert e_mean == pytest.approx(np.mean(values), rel=1e-14)
    assert sigma == pytest.approx(np.std(values, ddof=1), rel=1e-12)


def test_e_mean_sigma_small_n() -> None:
    e_mean, sigma = e_mean_sigma([0.004])
    assert e_mean == 0.004
    assert math.isnan(sigma)
    assert all(math.isnan(v) for v in e_mean_sigma([]))


def test_xi_hand_case() -> None:
    v_d = np.array([(1.0, 0.0), (0.0, 1.0), (0.6, 0.8)])
    v_e = np.array([(1.0, 0.0), (0.0, 0.0), (0.0, 0.0)])
    # Unit desired speeds: row errors 0, 1, 1 -> mean 2/3.
    assert xi(v_d, v_e) == pytest.approx(2.0 / 3.0)
    v_e2 = np.array([(4.0, 4.0), (0.0, 1.0), (0.6, 0.8)])
    # Row errors |(-3,-4)| = 5, 0, 0 -> 5/3.
    assert xi(v_d, v_e2) == pytest.approx(5.0 / 3.0)
    # Normalised by the desired speed: the same relative errors at 0.1 m/s give the same xi;
    # a standing row (v_d = 0) is skipped.
    assert xi(0.1 * v_d, 0.1 * v_e2) == pytest.approx(5.0 / 3.0)
    assert xi(np.vstack([0.1 * v_d, [0.0, 0.0]]), np.vstack([0.1 * v_e2, [1.0, 1.0]])) == pytest.approx(5.0 / 3.0)
    assert math.isnan(xi(np.zeros((2, 2)), np.ones((2, 2))))
    with pytest.raises(ValueError, match="same shape"):
        xi(v_d, v_e[:2])
    with pytest.raises(ValueError, match="N > 0"):
        xi(np.empty((0, 2)), np.empty((0, 2)))


def test_direction_error_hand_cases() -> None:
    v_d = np.array(
        [
            (1.0, 0.0),
            (1.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (2.0, 0.0),
            (0.0, 0.0),
            (1.0, 0.0),
        ]
    )
    v_a = np.array(
        [
            (0.0, 3.0),
            (-1.0, 0.0),
            (5.0, 0.0),
            (1.0, 0.0),
            (1.0, math.sqrt(3)),
            (1.0, 0.0),
            (0.0, 0.0),
        ]
    )
    expected = [90.0, 180.0, 0.0, 45.0, 60.0, np.nan, np.nan]
    np.testing.assert_allclose(direction_error_deg(v_d, v_a), expected, atol=1e-12)


def test_direction_error_matches_arccos_and_small_angles() -> None:
    rng = np.random.default_rng(8)
    a, b = rng.normal(size=(2, 100, 3))
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    np.testing.assert_allclose(direction_error_deg(a, b), np.degrees(np.arccos(cos)), atol=1e-9)
    # 1e-9 rad apart: arccos of the dot product would round to 0.
    tiny = direction_error_deg(np.array([(1.0, 0.0)]), np.array([(1.0, 1e-9)]))
    assert tiny[0] == pytest.approx(np.degrees(1e-9), rel=1e-6)
