"""Summation experiment (§III-A): both layouts learn n1 + n2; the joint code is the more accurate."""

import json

import numpy as np
import pytest

from dmsnn.config import load_config
from dmsnn.experiments.summation import reproduce, run_layout, summation_spec


@pytest.fixture(scope="module")
def cfg():
    return load_config("summation", ["summation.test_samples=60"])


def test_layout_sizes(cfg):
    n = cfg["summation"]["neurons_per_bundle"]
    one, two = summation_spec(cfg, "1d"), summation_spec(cfg, "2d")
    assert (one.n_inputs, one.n_outputs) == (2 * n, n)
    assert (two.n_inputs, two.n_outputs) == (n * n, n)
    # the joint bundle's activation is the product of the two 1-D Gaussians
    act = two.bundle("n1_n2").encode([0.3, 0.7])
    a1 = one.bundle("n1").encode(0.3)
    a2 = one.bundle("n2").encode(0.7)
    np.testing.assert_allclose(act, np.outer(a1, a2).ravel())


def test_both_layouts_learn_and_joint_is_better(cfg):
    r1 = run_layout(cfg, "1d", seed=3)
    r2 = run_layout(cfg, "2d", seed=3)
    for r in (r1, r2):
        assert r["silent_fraction"] <= 0.05
        # far better than a constant guess of the mean sum (about 16.7 % of the range for uniform inputs)
        assert r["mean_error_pct_of_range"] < 13.0
        assert np.corrcoef(r["true"][np.isfinite(r["decoded"])], r["decoded"][np.isfinite(r["decoded"])])[0, 1] > 0.8
    assert r2["mean_error_pct_of_range"] < 0.5 * r1["mean_error_pct_of_range"]


def test_reproduce_quick_contract(tmp_path, cfg):
    res = reproduce(load_config("summation"), tmp_path, quick=True, progress=False)
    data = json.loads((tmp_path / "results.json").read_text())
    for key in ("mean_error_1d_pct", "mean_error_2d_pct", "n_neurons_1d", "n_neurons_2d"):
        assert key in data
    assert data["n_neurons_2d"] > data["n_neurons_1d"]
    assert (tmp_path / "summation_scatter.png").stat().st_size > 0
    assert res["mean_error_2d_pct"] == data["mean_error_2d_pct"]
