"""Lateral inhibition inside an output bundle (eq. inter_inhib):
eps~_kj = gain * (exp(-(k-j)^2 / (sigma_n N)^2) - 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmsnn.model import InhibitionSpec, IzhikevichParams, NetworkSpec, lateral_inhibition
from dmsnn.model.layouts import SeparateLayout, Task

CASES = [(1, 0.1, 3.0), (8, 0.1, 3.0), (20, 0.25, 1.0), (17, 0.05, 0.0), (50, 1.0, 7.5)]


@pytest.mark.parametrize("n,sigma_n,gain", CASES)
def test_matches_formula(n, sigma_n, gain):
    w = lateral_inhibition(n, sigma_n, gain)
    assert w.shape == (n, n)
    for k in range(n):
        for j in range(n):
            expected = gain * (math.exp(-((k - j) ** 2) / (sigma_n * n) ** 2) - 1.0)
            assert w[k, j] == pytest.approx(expected, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("n,sigma_n,gain", CASES)
def test_structure(n, sigma_n, gain):
    w = lateral_inhibition(n, sigma_n, gain)
    np.testing.assert_array_equal(np.diag(w), np.zeros(n))
    np.testing.assert_array_equal(w, w.T)
    assert np.all(w <= 0.0)
    assert np.all(w >= -gain)
    # depends only on |k - j| (Toeplitz) and never gets weaker with distance
    for k in range(n):
        for j in range(n):
            assert w[k, j] == w[0, abs(k - j)] or math.isclose(w[k, j], w[0, abs(k - j)], rel_tol=1e-14)
    if n > 1:
        assert np.all(np.diff(w[0]) <= 0.0)


def test_far_neurons_approach_minus_gain():
    w = lateral_inhibition(40, 0.05, 3.0)  # sigma_n N = 2 neurons
    assert w[0, -1] == pytest.approx(-3.0, abs=1e-12)
    assert w[0, 1] == pytest.approx(3.0 * (math.exp(-1 / 4) - 1))


@pytest.mark.parametrize("args", [(0, 0.1, 1.0), (-3, 0.1, 1.0), (5, 0.0, 1.0), (5, -0.2, 1.0), (5, 0.1, -1.0)])
def test_bad_arguments_raise(args):
    with pytest.raises(ValueError):
        lateral_inhibition(*args)


def test_network_lateral_matrix_is_block_diagonal():
    inp = IzhikevichParams(0.1, 0.2, -65.0, 2.0)
    out = IzhikevichParams(0.02, 0.15, -55.0, 6.0)
    task = Task(("theta1",), ("thetadot1", "thetadot2"), velocity_dim=1)
    ranges = {"theta1": (0, 1), "xdot1": (0, 1), "thetadot1": (-1, 1), "thetadot2": (-2, 2)}
    bundles = SeparateLayout(task, 6, 1.5, neurons_per_bundle=6, width_steps=1.5).bundles(ranges, inp, out)
    spec = NetworkSpec(bundles, inhibition=InhibitionSpec(sigma_n=0.2, gain=2.0))
    lat = spec.lateral_matrix()
    assert lat.shape == (12, 12)
    block = lateral_inhibition(6, 0.2, 2.0)
    np.testing.assert_array_equal(lat[:6, :6], block)
    np.testing.assert_array_equal(lat[6:, 6:], block)
    np.testing.assert_array_equal(lat[:6, 6:], 0.0)
    np.testing.assert_array_equal(lat[6:, :6], 0.0)
