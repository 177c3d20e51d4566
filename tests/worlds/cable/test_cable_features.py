"""Shape features against closed forms, and the contour distance."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmsnn.errors import ConfigError, SensorError
from dmsnn.worlds.cable import SHIPPED, CablePlant, FourierFeatures, PointFeatures, contour_rms_m
from dmsnn.worlds.cable import resample_by_arc_length as resample

L = 0.3


def straight(n: int) -> np.ndarray:
    rho = np.linspace(0.0, 1.0, n)
    return np.column_stack([L * rho, np.zeros(n)])


def test_names_dims_and_units():
    f = FourierFeatures(2)
    assert f.dim == 6 and f.unit == "m"
    assert f.names == ("a0_x", "a1_x", "a2_x", "a0_z", "a1_z", "a2_z")
    p = PointFeatures()
    assert p.dim == 6 and p.names == ("p25_x", "p50_x", "p75_x", "p25_z", "p50_z", "p75_z")


def test_a_straight_line_has_the_cosine_series_of_its_even_extension():
    """x = L rho on [0, 1] extended evenly: a_0 = L/2, a_k = -4L / (pi k)^2 for odd k, 0 for even k."""
    a = FourierFeatures(4)(straight(4001))
    expected = [L / 2, -4 * L / np.pi**2, 0.0, -4 * L / (9 * np.pi**2), 0.0]
    np.testing.assert_allclose(a[:5], expected, atol=5e-4)  # least squares on the truncated series, not exact
    np.testing.assert_allclose(a[5:], 0.0, atol=1e-15)


def test_a_curve_built_from_coefficients_is_recovered_exactly():
    f = FourierFeatures(3)
    coefficients = np.array([0.12, -0.05, 0.01, 0.003, -0.04, 0.02, -0.006, 0.001])
    curve = f.reconstruct(coefficients, 41)
    np.testing.assert_allclose(f(curve), coefficients, atol=1e-14)
    np.testing.assert_allclose(curve[0], [coefficients[:4].sum(), coefficients[4:].sum()])


@given(st.lists(st.floats(-0.1, 0.1), min_size=6, max_size=6), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2))
@settings(max_examples=25, deadline=None)
def test_a_translation_moves_only_a0(coefficients, dx, dz):
    f = FourierFeatures(2)
    curve = f.reconstruct(np.array(coefficients), 41)
    shifted = f(curve + [dx, dz]) - f(curve)
    np.testing.assert_allclose(shifted, [dx, 0, 0, dz, 0, 0], atol=1e-12)


def test_reconstruction_error_decreases_with_harmonics():
    plant = CablePlant(SHIPPED)
    plant.reset(np.array([0.2, -0.06, 0.5]))
    points = resample(plant.centerline_m(), 41)
    errors = []
    for n in range(7):
        f = FourierFeatures(n)
        errors.append(np.sqrt(np.mean(np.sum((f.reconstruct(f(points), 41) - points) ** 2, axis=1))))
    assert all(b < a for a, b in zip(errors, errors[1:]))
    assert errors[1] < 0.05 and errors[6] < errors[1] / 10  # 33 mm at N = 1, 8.6 mm at N = 2, 2.9 mm at N = 6


def test_more_harmonics_than_points_are_refused():
    with pytest.raises(ConfigError, match="at least 6 contour points"):
        FourierFeatures(5)(straight(5))
    with pytest.raises(ConfigError, match="n_harmonics"):
        FourierFeatures(-1)
    with pytest.raises(ConfigError, match="features must have shape"):
        FourierFeatures(1).reconstruct(np.zeros(6), 41)


def test_point_features_of_a_straight_line():
    np.testing.assert_allclose(PointFeatures()(straight(41)), [0.075, 0.15, 0.225, 0, 0, 0], atol=1e-15)
    with pytest.raises(ConfigError, match="rho"):
        PointFeatures((0.5, 0.25))


def test_contour_rms():
    a = straight(41)
    assert contour_rms_m(a, a) == 0.0
    assert contour_rms_m(a, a + [0.003, 0.004]) == pytest.approx(0.005)
    with pytest.raises(ConfigError, match="21 points"):
        contour_rms_m(a, straight(21))
    with pytest.raises(ConfigError, match="long"):
        contour_rms_m(a, a * 1.1)
    with pytest.raises(SensorError, match="NaN"):
        contour_rms_m(a, np.full_like(a, np.nan))


def test_resampling_is_equal_in_arc_length():
    bent = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.2]])
    out = resample(bent, 31)
    np.testing.assert_allclose(np.linalg.norm(np.diff(out, axis=0), axis=1), 0.01, atol=1e-12)
