"""The shape experiment's figures (dmsnn.experiments.shape) checked by what they draw: the RMS curves are the
median and quartiles of the trials' RMS, and the contour panels replay the trials to the shapes the loop sensed, over
the camera's image of the target."""

from __future__ import annotations

import numpy as np
import pytest
from drawn import legend_texts
from matplotlib.colors import to_rgb

from dmsnn.config import load_config
from dmsnn.experiments import shape
from dmsnn.worlds import make_world
from dmsnn.worlds.cable import CableCamera, OrthoGeometry, ServoSettings, shape_servo_trial
from dmsnn.worlds.cable.geometry import contour_rms_m


@pytest.fixture
def drawn(keep_figures):
    return keep_figures(shape)


def test_rms_figure_draws_the_median_and_quartiles_of_the_trials_each_holding_its_last(drawn, tmp_path):
    curves = {"dmsnn": [[0.010, 0.005, 0.002], [0.012, 0.004]], "broyden": [[0.020, 0.010, 0.008, 0.006]]}
    shape.rms_figure(curves, 2.0, tmp_path / "r.png")
    (ax,) = drawn[0].axes
    dmsnn, broyden, success = ax.lines
    # dmsnn in mm, the shorter trial held at 4: [10, 5, 2] and [12, 4, 4]
    np.testing.assert_allclose(dmsnn.get_xydata(), [[0, 11.0], [1, 4.5], [2, 3.0]])
    np.testing.assert_allclose(broyden.get_xydata(), [[0, 20.0], [1, 10.0], [2, 8.0], [3, 6.0]])
    band, _ = ax.collections  # the quartiles between which each median runs, in its colour
    edge = band.get_paths()[0].vertices
    for x, q1, q3 in [(0, 10.5, 11.5), (1, 4.25, 4.75), (2, 2.5, 3.5)]:
        assert np.isclose(edge, [x, q1]).all(axis=1).any() and np.isclose(edge, [x, q3]).all(axis=1).any()
    assert to_rgb(band.get_facecolor()[0]) == to_rgb(dmsnn.get_color())
    np.testing.assert_array_equal(success.get_ydata(), [2.0, 2.0])
    assert ax.get_yscale() == "log"
    assert ax.get_xlabel() == "gripper moves" and ax.get_ylabel() == "contour RMS to the target (mm)"
    assert legend_texts(ax) == ["dmsnn (2 trials)", "broyden (1 trials)", "success 2 mm"]


class Constant:
    """A controller that always asks for the same pose velocity (m/s, m/s, rad/s)."""

    name = "constant"

    def __init__(self, qdot):
        self.qdot = np.asarray(qdot, dtype=float)

    def reset(self, q):
        pass

    def command(self, q, v_desired):
        return self.qdot


@pytest.mark.render
def test_contours_figure_replays_each_trial_to_the_shapes_it_sensed_over_the_target_image(drawn, tmp_path):
    world = make_world(load_config("cable-shape", ['shape_servo.sensor="truth"']))
    settings = ServoSettings(max_steps=6)
    with world.opened() as (plant, sensor):
        tasks = world.tasks(plant, sensor, 2, seed=3)
        kept = [(t, shape_servo_trial(plant, sensor, Constant(q), t.target_points, settings, start=t.start))
                for t, q in zip(tasks, ([0.01, 0.0, 0.0], [0.0, -0.01, 0.05]))]  # fmt: skip
        camera = CableCamera(plant)
        try:
            images = []
            for task, _ in kept:
                plant.reset(task.target_pose)
                images.append(camera.render())
        finally:
            camera.close()
    shape.contours_figure(world, kept, tmp_path / "c.png")
    axes = drawn[0].axes
    assert len(axes) == 2
    geometry = OrthoGeometry.of(world.spec)
    for ax, (task, result), image in zip(axes, kept, images):
        (shown,) = ax.images  # the camera's view of the target, in mm of the cable's plane
        np.testing.assert_array_equal(shown.get_array(), image)
        left, right, bottom, top = shown.get_extent()
        assert right - left == pytest.approx(1e3 * (geometry.width - 1) / geometry.pixels_per_m)
        assert top - bottom == pytest.approx(1e3 * (geometry.height - 1) / geometry.pixels_per_m)
        np.testing.assert_allclose([(left + right) / 2, (bottom + top) / 2], 1e3 * np.asarray(geometry.center_m))
        start, target = ax.lines[-2:]
        np.testing.assert_allclose(target.get_xydata(), 1e3 * task.target_points)
        path = ax.lines[:-2]
        n = len(result.rms_m)
        drawn_at = [j for j in range(n) if j % 5 == 0 or j == n - 1]
        assert len(path) == len(drawn_at)
        for line, j in zip(path, drawn_at):  # each drawn shape is the one the loop sensed at that move
            assert contour_rms_m(line.get_xydata() / 1e3, task.target_points) == pytest.approx(
                result.rms_m[j], abs=1e-7
            )
        np.testing.assert_allclose(start.get_xydata(), path[0].get_xydata())
        assert ax.get_title() == f"{result.stop}, {result.steps} moves, {1e3 * result.final_rms_m:.2f} mm"
        assert ax.get_xlabel() == "x (mm)"
    assert axes[0].get_ylabel() == "z (mm)" and axes[1].get_ylabel() == ""
    assert legend_texts(axes[0]) == ["start", "target"]
