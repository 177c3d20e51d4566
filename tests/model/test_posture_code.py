"""The budgeted posture code of the conjunctive layout: evenly spread centres, its Gaussian fields, the budget that
sizes it, the joint relevance measured from samples, and what the trained model records."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dmsnn.config import load_config
from dmsnn.errors import ConfigError
from dmsnn.model.coding import CentresCode, box_centres
from dmsnn.model.layouts import Task, make_layout
from dmsnn.model.neurons import neuron_from_table
from dmsnn.robots import PlanarArm
from dmsnn.settings_tree import load_settings
from dmsnn.training.datasets import Samples
from dmsnn.training.posture_metric import joint_relevance


@pytest.mark.parametrize("dim,size", [(2, 50), (6, 300)])
def test_box_centres_cover_the_box_evenly(dim, size):
    """Every point of the box has a centre near it: the largest distance from 2000 random points to their nearest
    centre is at most ~2x the typical one, and far below that of as many random centres."""
    c = box_centres((1.0,) * dim, size)
    assert c.shape == (size, dim) and np.all((c >= 0) & (c <= 1))
    pts = np.random.default_rng(5).random((2000, dim))
    d = cKDTree(c).query(pts)[0]
    rand = cKDTree(np.random.default_rng(6).random((size, dim))).query(pts)[0]
    assert d.max() < 2.5 * np.median(d)
    assert d.max() < rand.max() and d.mean() < rand.mean()
    assert np.array_equal(c, box_centres((1.0,) * dim, size))  # deterministic


def test_box_centres_follow_the_extent():
    """An axis of small extent gets few divisions: the centres' spread along it is as small as its extent."""
    c = box_centres((1.0, 0.1), 40)
    assert c[:, 1].max() <= 0.1 and np.ptp(c[:, 0]) > 0.8


def test_centres_code_is_gaussian_in_scaled_distance():
    code = CentresCode((0.0, -1.0), (2.0, 1.0), 30, 0.8, (1.0, 0.5))
    centre = code.centers[7]
    act = code.encode(centre)
    assert act.shape == (30,) and act[7] == pytest.approx(1.0)
    x = centre + np.array([0.2, 0.4])  # scaled: (0.2 / 2 * 1.0, 0.4 / 2 * 0.5) = (0.1, 0.1)
    want = np.exp(-(0.1**2 + 0.1**2) / (2 * code.sigma**2))
    assert code.encode(x)[7] == pytest.approx(want, rel=1e-12)
    assert code.encode(np.stack([centre, x])).shape == (2, 30)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"lo": (0.0,), "hi": (0.0,)}, "hi > lo"),
        ({"size": 1}, "size"),
        ({"width": 0.0}, "width"),
        ({"scales": (0.0, 0.0)}, "scales"),
        ({"scales": (1.5, 0.2)}, "scales"),
    ],
)
def test_centres_code_rejects_bad_settings(kwargs, match):
    args = {"lo": (0.0, 0.0), "hi": (1.0, 1.0), "size": 10, "width": 1.0, "scales": None, **kwargs}
    with pytest.raises(ValueError, match=match):
        CentresCode(**args)


def _conjunctive(n_joints: int, *sets: str):
    cfg = load_config(None, ["network.layout=conjunctive", *sets])
    return make_layout(cfg["network"], Task.differential_map(n_joints, 3))


def test_auto_keeps_the_grid_while_it_fits_and_spends_the_budget_otherwise():
    assert _conjunctive(3).posture == ("grid", 8**3)  # 8^3 x 32 = 16384 inputs: the product grid, as before
    code, cells = _conjunctive(6).posture  # 8^6 x 32 = 8.4 M: centres within 19500
    assert code == "centres" and cells == 19500 // 32
    assert type(_conjunctive(6)).n_input_neurons(_conjunctive(6)._settings(), _conjunctive(6).task) == cells * 32
    assert _conjunctive(
        3, "network.conjunctive.posture_code=centres", "network.conjunctive.max_input_neurons=800"
    ).posture == ("centres", 25)  # 800 // 32
    with pytest.raises(ConfigError, match="max_input_neurons"):
        _conjunctive(6, "network.conjunctive.max_input_neurons=20")


def test_joint_relevance_finds_the_joints_the_map_depends_on():
    """A 3-link planar arm whose last link has no length, so its joint moves nothing: that joint comes out near 0,
    the elbow (which shapes J) well above it."""
    arm = PlanarArm([0.4, 0.3, 1e-6], [[0, 60], [30, 120], [0, 90]])
    rng = np.random.default_rng(0)
    q = arm.sample_joints(rng, 4000)
    xdot = rng.normal(size=(4000, 2))
    thetadot = np.stack([np.linalg.pinv(arm.jacobian(a)) @ v for a, v in zip(q, xdot)])
    rel = joint_relevance(Samples(q, xdot, thetadot), arm.joint_ranges_rad)
    assert rel.shape == (3,) and rel.max() == 1.0 and np.all(rel >= 0)
    assert rel[2] < 0.05 and rel[1] > 0.3


def test_a_trained_model_records_the_scales_it_used(tmp_path):
    from dmsnn.modelio import load_model, save_model
    from dmsnn.training import train

    cfg = load_config(
        "ur5e-kinematic",
        ["training.iterations=200", "training.checkpoint_every=200", "network.conjunctive.max_input_neurons=1600"],
    )
    model = train(load_settings(cfg)).model
    scales = model.settings.get("network.conjunctive.joint_scales")
    assert isinstance(scales, list) and len(scales) == 6 and max(scales) == 1.0
    assert scales[5] < 0.1  # the flange joint turns the flange about itself: it moves no point of the task
    assert model.spec.inputs[0].codes[0].extent == tuple(scales)
    save_model(model, tmp_path / "m.npz")
    again = load_model(tmp_path / "m.npz")
    assert again.settings.get("network.conjunctive.joint_scales") == scales
    np.testing.assert_array_equal(again.spec.inputs[0].codes[0].centers, model.spec.inputs[0].codes[0].centers)


def test_a_centres_margin_spreads_the_centres_past_the_box_and_still_clips_values():
    """With margin m the centres cover [-m, 1 + m] on each scaled axis (some lie outside the box), margin 0 is the
    box's own centres, and a value beyond the box is coded as the box's face."""
    plain = CentresCode((0.0, 0.0), (1.0, 2.0), 60, 0.7)
    wide = CentresCode((0.0, 0.0), (1.0, 2.0), 60, 0.7, margin=0.1)
    np.testing.assert_array_equal(plain.unit_centers, box_centres((1.0, 1.0), 60))
    u = wide.unit_centers
    assert u.min() < 0 and u.max() > 1 and u.min() >= -0.1 and u.max() <= 1.1
    assert wide.spacing > plain.spacing  # the same number of centres over a larger box
    np.testing.assert_allclose(wide.centers[:, 1], u[:, 1] * 2.0)  # value units: the scaled box stretched back
    np.testing.assert_array_equal(wide.encode(np.array([1.5, -3.0])), wide.encode(np.array([1.0, 0.0])))
    with pytest.raises(ValueError, match="margin"):
        CentresCode((0.0,), (1.0,), 10, margin=-0.1)


def test_the_centres_code_asks_for_postures_on_the_limits_and_the_grid_does_not():
    """The layout's training edge margin: ``edge_margin`` with the centres code, 0 with the product grid."""
    assert _conjunctive(6).training_edge_margin() == 0.2
    assert _conjunctive(6, "network.conjunctive.edge_margin=0.3").training_edge_margin() == 0.3
    assert _conjunctive(3).training_edge_margin() == 0.0  # the grid: it has centres on the range's ends
    neuron = neuron_from_table(load_config(None)["network"]["input_neuron"])
    ranges = {f"theta{k}": (0.0, 1.0) for k in range(1, 7)}
    bundle = _conjunctive(6, "network.conjunctive.centres_margin=0.25").input_bundles(ranges, neuron)[0]
    assert bundle.codes[0].margin == 0.25


def test_auto_directions_follow_the_velocitys_dimension():
    """``directions = "auto"``: 16 on the circle, 32 on the sphere; a number is taken as given."""
    cfg = load_config(None, ["network.layout=conjunctive"])
    assert cfg["network"]["conjunctive"]["directions"] == "auto"
    assert make_layout(cfg["network"], Task.differential_map(2, 2)).n_directions == 16
    assert _conjunctive(6).n_directions == 32
    assert _conjunctive(6, "network.conjunctive.directions=24").n_directions == 24
    with pytest.raises(ConfigError, match=r"directions must be one of \['auto'\] or an integer in \[2, 4096\]"):
        load_config(None, ["network.conjunctive.directions=1.5"])
