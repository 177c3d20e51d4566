"""The cable plant: its spec's validation, quasi-static moves, the canonical reset, snapshots and snaps."""

import math

import numpy as np
import pytest

from dmsnn.errors import ConfigError
from dmsnn.worlds.cable import SHIPPED, SOFT, CablePlant, CableSpec, resample_by_arc_length
from dmsnn.worlds.cable.geometry import contour_rms_m


@pytest.fixture(scope="module")
def plant():
    p = CablePlant(SHIPPED)
    yield p
    p.close()


@pytest.mark.parametrize(
    "values, field",
    [
        ({"n_links": 1}, "n_links"),
        ({"n_links": 20.0}, "n_links"),
        ({"length_m": float("nan")}, "length_m"),
        ({"x_range_m": (0.2,)}, "x_range_m"),
        ({"z_range_m": (0.05, -0.05)}, "z_range_m"),
        ({"home": (0.3, 0.0, 0.0)}, "home x"),
        ({"x_range_m": (0.17, 0.299)}, "gripper box"),
        ({"settle_tol_rad_s": 0.0}, "settle_tol_rad_s"),
        ({"pixels_per_m": 100.0}, "pixels_per_m"),
        ({"stiffness": 1.0}, "unknown field"),
    ],
)
def test_spec_refuses_bad_fields_naming_them(values, field):
    with pytest.raises(ConfigError, match=field):
        CableSpec.from_mapping(values)


def test_spec_from_mapping_keeps_defaults_and_takes_lists():
    spec = CableSpec.from_mapping({"mass_kg": 0.04, "home": [0.2, 0.0, 0.1]})
    assert spec.mass_kg == 0.04 and spec.home == (0.2, 0.0, 0.1) and spec.n_links == SHIPPED.n_links


def test_variants_gravity_numbers():
    assert 4 < SHIPPED.gravity_number() < 6  # stiffness-dominated
    assert SOFT.gravity_number() > 50  # gravity-dominated


def test_reset_is_canonical_and_home(plant):
    plant.reset()
    first = plant.centerline_m()
    np.testing.assert_allclose(plant.pose, SHIPPED.home)
    plant.move_to(np.array([0.25, 0.05, -0.6]))
    plant.reset()
    np.testing.assert_allclose(plant.centerline_m(), first, atol=1e-6)
    assert first[:, 1].min() < -0.05  # the canonical shape buckles downwards, under gravity


def test_move_settles_at_the_gripper(plant):
    plant.reset()
    target = np.array([0.2, -0.05, math.radians(20)])
    report = plant.move_to(target)
    assert report.converged and not report.clipped and not report.snapped
    assert report.residual_rad_s < SHIPPED.settle_tol_rad_s
    assert report.submoves == math.ceil(math.hypot(0.02, 0.03) / SHIPPED.max_submove_m)
    line = plant.centerline_m()
    assert report.weld_residual_m < 1e-3
    np.testing.assert_allclose(line[-1], target[:2], atol=1e-3)
    tangent = line[-1] - line[-2]
    assert math.atan2(tangent[1], tangent[0]) == pytest.approx(target[2], abs=math.radians(2))
    np.testing.assert_allclose(line[0], [0.0, 0.0], atol=1e-9)


def test_command_is_clipped_to_the_box(plant):
    plant.reset()
    report = plant.command(np.array([1.0, -1.0, 2.0]))
    assert report.clipped
    np.testing.assert_allclose(plant.pose, [SHIPPED.x_range_m[1], SHIPPED.z_range_m[0], SHIPPED.pitch_range_rad[1]])
    with pytest.raises(ConfigError, match="dr"):
        plant.command(np.array([0.0, np.nan, 0.0]))


def test_snapshot_restore_repeats_exactly(plant):
    plant.reset()
    state = plant.snapshot()
    plant.command(np.array([0.003, -0.002, 0.03]))
    after = plant.centerline_m()
    plant.restore(state)
    np.testing.assert_allclose(plant.pose, SHIPPED.home)
    plant.command(np.array([0.003, -0.002, 0.03]))
    np.testing.assert_array_equal(plant.centerline_m(), after)


def test_a_plant_that_cannot_settle_in_its_cap_says_so():
    p = CablePlant(CableSpec.from_mapping({"settle_cap_steps": 10}))
    report = p.command(np.array([0.003, 0.0, 0.0]))
    assert not report.converged and report.steps == 10 * report.submoves
    assert report.residual_rad_s >= p.spec.settle_tol_rad_s


def test_snap_through_is_detected(plant):
    """Stretching the cable and turning the gripper down snaps its downward buckle up (a snap can outlast the
    settle cap: the move is then also unconverged)."""
    plant.reset(np.array([0.231, 0.017, 0.069]))
    assert plant.centerline_m()[:, 1].min() < -0.05
    report = plant.move_to(np.array([0.264, 0.031, -0.781]))
    assert report.snapped
    assert plant.centerline_m()[:, 1].min() > -0.001 and plant.centerline_m()[:, 1].max() > 0.05
    plant.reset()
    assert not plant.command(np.array([0.003, 0.003, 0.05])).snapped


def test_soft_variant_changes_the_shape_by_10_mm():
    """At every pose tried, the soft variant settles at least 10 mm RMS (arc-length matched) from the shipped."""
    shipped, soft = CablePlant(SHIPPED), CablePlant(SOFT)
    rng = np.random.default_rng(1)
    for pose in [np.array(SHIPPED.home), *(rng.uniform(shipped.lo, shipped.hi) for _ in range(3))]:
        shipped.reset(pose)
        soft.reset(pose)
        a = resample_by_arc_length(shipped.centerline_m(), 41)
        b = resample_by_arc_length(soft.centerline_m(), 41)
        assert contour_rms_m(a, b, length_tol_m=0.05) > 0.010
