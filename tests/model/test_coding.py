"""Population coding (eq. alpha_i) and central-neuron voting decoding (eq. psi_est).

Ground truth is written independently in the tests: the Gaussian tuning curve
alpha_i = exp(-(psi - psi_c)^2 / (2 sigma^2)) and psi_est = sum(psi_i alpha_i) / sum(alpha_i).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmsnn.model import Bundle, IzhikevichParams, PopulationCode

NEURON = IzhikevichParams(0.1, 0.2, -65.0, 2.0)


def gaussian_activation(x: float, lo: float, hi: float, n: int, sigma: float) -> np.ndarray:
    """alpha_i written out neuron by neuron (no vectorised shortcut shared with the package)."""
    step = (hi - lo) / (n - 1)
    return np.array([math.exp(-((x - (lo + i * step)) ** 2) / (2.0 * sigma * sigma)) for i in range(n)])


def voting(activity: np.ndarray, lo: float, hi: float) -> float:
    n = len(activity)
    step = (hi - lo) / (n - 1)
    num = sum((lo + i * step) * a for i, a in enumerate(activity))
    return num / sum(activity)


def truncation_bias_bound(distance: float, sigma: float) -> float:
    """Mean shift of a Gaussian cut at ``distance`` on one side: sigma * phi(z) / Phi(z), z = distance/sigma.

    Away from the edges this truncation bias vanishes and what is left is the lattice
    (aliasing) error of sampling the Gaussian on a grid of step h, see :func:`aliasing_bound`.
    """
    z = distance / sigma
    phi = math.exp(-0.5 * z * z) / math.sqrt(2 * math.pi)
    Phi = 0.5 * (1.0 + math.erf(z / math.sqrt(2)))
    return sigma * phi / Phi


def aliasing_bound(code: PopulationCode) -> float:
    """Centroid error of a Gaussian of width sigma = w h sampled on an infinite grid of step h.

    By Poisson summation the leading term is (4 pi sigma^2 / h) exp(-2 pi^2 w^2) sin(2 pi x / h);
    we allow twice its amplitude (w >= 1 makes it ~1e-8 h).
    """
    h = (code.hi - code.lo) / (code.size - 1)
    return 2.0 * 4.0 * math.pi * code.sigma**2 / h * math.exp(-2.0 * math.pi**2 * code.width_steps**2)


def decoding_bound(code: PopulationCode, x: float) -> float:
    dist = min(x - code.lo, code.hi - x)
    return truncation_bias_bound(dist, code.sigma) + aliasing_bound(code) + 1e-12 * (code.hi - code.lo)


# ---------------------------------------------------------------- PopulationCode


@pytest.mark.parametrize("lo,hi,n,w", [(-1.0, 1.0, 21, 1.5), (0.0, 10.0, 5, 1.0), (-3.0, 7.0, 40, 2.5)])
def test_sigma_formula(lo, hi, n, w):
    code = PopulationCode(lo, hi, n, w)
    assert code.sigma == pytest.approx(w * (hi - lo) / (n - 1), rel=1e-12)
    np.testing.assert_allclose(code.centers, [lo + i * (hi - lo) / (n - 1) for i in range(n)], rtol=0, atol=1e-12)


def test_default_width_is_one_and_a_half_steps():
    code = PopulationCode(0.0, 2.0, 11)
    assert code.sigma == pytest.approx(1.5 * 0.2)


@pytest.mark.parametrize("lo,hi,n,w", [(-1.0, 1.0, 21, 1.5), (0.0, 10.0, 7, 1.0), (-3.0, 7.0, 40, 2.5)])
def test_encode_matches_gaussian_tuning_curve(lo, hi, n, w):
    code = PopulationCode(lo, hi, n, w)
    sigma = w * (hi - lo) / (n - 1)
    for x in np.linspace(lo, hi, 37):
        np.testing.assert_allclose(code.encode(x), gaussian_activation(x, lo, hi, n, sigma), rtol=1e-12, atol=0)


def test_encode_peak_and_neighbour_values():
    code = PopulationCode(0.0, 1.0, 11, 1.5)
    act = code.encode(0.5)
    assert act[5] == pytest.approx(1.0)
    # one grid step away: exp(-step^2 / (2 (1.5 step)^2)) = exp(-1/4.5)
    assert act[4] == pytest.approx(math.exp(-1 / 4.5))
    assert act[6] == pytest.approx(math.exp(-1 / 4.5))
    assert np.all((act > 0) & (act <= 1))


def test_batch_encode_shape_and_rows():
    code = PopulationCode(-2.0, 2.0, 13, 1.5)
    xs = np.array([-2.5, -1.0, 0.0, 0.3, 2.0, 9.0])
    batch = code.encode(xs)
    assert batch.shape == (6, 13)
    for row, x in zip(batch, xs):
        np.testing.assert_array_equal(row, code.encode(float(x)))
    assert code.encode(0.1).shape == (13,)


def test_encode_clips_to_range():
    code = PopulationCode(-1.0, 1.0, 9, 1.5)
    np.testing.assert_array_equal(code.encode(5.0), code.encode(1.0))
    np.testing.assert_array_equal(code.encode(-1e6), code.encode(-1.0))
    # the clipped value is decoded as an in-range value
    assert -1.0 <= code.decode(code.encode(50.0)) <= 1.0


def test_decode_matches_voting_formula():
    rng = np.random.default_rng(0)
    code = PopulationCode(-4.0, 6.0, 17, 1.5)
    for _ in range(20):
        counts = rng.integers(0, 10, size=17).astype(float)
        counts[rng.integers(17)] += 1  # not silent
        assert code.decode(counts) == pytest.approx(voting(counts, -4.0, 6.0), rel=1e-12, abs=1e-12)


def test_decode_silent_bundle_is_nan():
    code = PopulationCode(0.0, 1.0, 8)
    assert math.isnan(code.decode(np.zeros(8)))
    assert math.isnan(code.decode(np.zeros(8, dtype=np.int64)))


@pytest.mark.parametrize("n", [11, 21, 41])
@pytest.mark.parametrize("w", [1.0, 1.5, 2.0])
def test_round_trip_interior(n, w):
    lo, hi = -2.0, 3.0
    code = PopulationCode(lo, hi, n, w)
    sigma = code.sigma
    for x in np.linspace(lo, hi, 801):
        dist = min(x - lo, hi - x)
        if dist < 2 * sigma:
            continue
        err = abs(code.decode(code.encode(x)) - x)
        assert err <= decoding_bound(code, x), (x, err)
        if dist >= 4 * sigma:
            assert err < 1e-4 * (hi - lo)


@settings(max_examples=200, deadline=None)
@given(frac=st.floats(0.0, 1.0), n=st.integers(15, 60), w=st.floats(1.0, 2.0))
def test_round_trip_property(frac, n, w):
    lo, hi = -1.0, 1.0
    code = PopulationCode(lo, hi, n, w)
    sigma = code.sigma
    x = lo + frac * (hi - lo)
    dec = code.decode(code.encode(x))
    dist = min(x - lo, hi - x)
    assert lo <= dec <= hi
    tol = aliasing_bound(code) + 1e-12
    if dist >= 2 * sigma:
        assert abs(dec - x) <= decoding_bound(code, x)
    # near an edge the estimate is pulled towards the centre, never pushed outwards
    mid = 0.5 * (lo + hi)
    if x < mid:
        assert dec >= x - tol
    elif x > mid:
        assert dec <= x + tol


def test_edge_bias_towards_centre():
    code = PopulationCode(-1.0, 1.0, 21, 1.5)
    lo_dec = code.decode(code.encode(-1.0))
    hi_dec = code.decode(code.encode(1.0))
    assert lo_dec > -1.0 + 0.5 * code.sigma  # strongly biased inwards (half-Gaussian)
    assert hi_dec < 1.0 - 0.5 * code.sigma
    # symmetric code: biases mirror each other
    assert lo_dec == pytest.approx(-hi_dec, abs=1e-12)
    # half-Gaussian estimate: the mean of a one-sided Gaussian is sigma*sqrt(2/pi) from its edge
    assert 1.0 + lo_dec == pytest.approx(code.sigma * math.sqrt(2 / math.pi), rel=0.25)


def test_decoded_value_is_monotone():
    code = PopulationCode(0.0, 1.0, 12, 1.5)
    xs = np.linspace(-0.2, 1.2, 400)
    dec = np.array([code.decode(code.encode(x)) for x in xs])
    assert np.all(np.diff(dec) >= -1e-12)


@pytest.mark.parametrize(
    "args",
    [
        (1.0, 1.0, 5),
        (2.0, 1.0, 5),
        (0.0, float("inf"), 5),
        (float("nan"), 1.0, 5),
        (0.0, 1.0, 1),
        (0.0, 1.0, 5, 0.0),
        (0.0, 1.0, 5, -1.0),
    ],
)
def test_bad_code_arguments_raise(args):
    with pytest.raises(ValueError):
        PopulationCode(*args)


# ---------------------------------------------------------------- Bundle


def test_bundle_product_code_is_outer_product():
    c1 = PopulationCode(-1.0, 1.0, 5, 1.5)
    c2 = PopulationCode(0.0, 10.0, 7, 1.0)
    b = Bundle("joint", "input", (c1, c2), NEURON)
    assert b.size == 35
    for x1, x2 in [(0.0, 5.0), (-0.7, 9.1), (1.0, 0.0), (3.0, -2.0)]:
        a1 = gaussian_activation(min(max(x1, -1.0), 1.0), -1.0, 1.0, 5, c1.sigma)
        a2 = gaussian_activation(min(max(x2, 0.0), 10.0), 0.0, 10.0, 7, c2.sigma)
        expected = np.array([a1[i] * a2[j] for i in range(5) for j in range(7)])  # row-major: first code slowest
        np.testing.assert_allclose(b.encode(np.array([x1, x2])), expected, rtol=1e-12, atol=0)
        np.testing.assert_allclose(b.encode([x1, x2]), np.outer(c1.encode(x1), c2.encode(x2)).ravel(), rtol=1e-12)


def test_bundle_three_codes():
    codes = (PopulationCode(0, 1, 3), PopulationCode(0, 1, 4), PopulationCode(0, 1, 2))
    b = Bundle("j3", "input", codes, NEURON)
    x = [0.2, 0.9, 0.4]
    expected = np.einsum("i,j,k->ijk", *(c.encode(v) for c, v in zip(codes, x))).ravel()
    np.testing.assert_allclose(b.encode(x), expected, rtol=1e-12)
    assert b.size == 24


def test_bundle_wrong_number_of_values_raises():
    b = Bundle("joint", "input", (PopulationCode(0, 1, 3), PopulationCode(0, 1, 3)), NEURON)
    with pytest.raises(ValueError):
        b.encode(0.5)
    with pytest.raises(ValueError):
        b.encode([0.1, 0.2, 0.3])


def test_bundle_decode_refuses_product_codes():
    b = Bundle("joint", "output", (PopulationCode(0, 1, 3), PopulationCode(0, 1, 3)), NEURON)
    with pytest.raises(ValueError):
        b.decode(np.ones(9))


def test_bundle_1d_encode_decode():
    code = PopulationCode(-2.0, 2.0, 15, 1.5)
    b = Bundle("x", "output", (code,), NEURON)
    assert b.size == 15
    np.testing.assert_array_equal(b.encode(0.3), code.encode(0.3))
    assert b.decode(b.encode(0.3)) == pytest.approx(0.3, abs=1e-4)
    assert math.isnan(b.decode(np.zeros(15)))
