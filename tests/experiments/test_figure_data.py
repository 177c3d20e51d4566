"""The paper's figures checked by what they draw: the lines, points, images and colour limits in each Matplotlib
Axes equal the data they were drawn from, and the axes carry their labels (with units) and legends. (That each
figure also writes a readable, non-blank PNG atomically is tests/experiments/test_figures.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest
from drawn import legend_texts
from matplotlib.figure import Figure

from dmsnn.experiments import adaptation, evaluate, network_figures, planar2dof, summation, sweep
from dmsnn.experiments.adaptation import plot_adaptation
from dmsnn.experiments.camera import report
from dmsnn.experiments.camera.report import plot_babbling, plot_error_traces, plot_velocity_comparison
from dmsnn.experiments.evaluate import plot_servo_2d
from dmsnn.experiments.network_figures import plot_firing, plot_weights
from dmsnn.experiments.planar2dof import plot_err_std, plot_err_trials
from dmsnn.experiments.summation import plot_summation
from dmsnn.experiments.sweep import plot_sweep
from dmsnn.tuning import plots
from dmsnn.tuning.plots import plot_stdp


@pytest.fixture
def drawn(keep_figures) -> list[Figure]:
    """The figures the plot functions draw, kept whole instead of saved (conftest's keep_figures)."""
    return keep_figures(adaptation, evaluate, network_figures, planar2dof, summation, sweep, report, plots)


def labelled(line) -> str:
    return line.get_label()


def test_err_trials_draws_the_success_rate_and_the_error_only_where_enough_trials_succeeded(drawn, tmp_path):
    it = [0, 100, 200, 300]
    series = [
        {"label": "a", "iterations": it, "success_rate": [0.0, 0.5, 0.85, 1.0], "e_mean_mm": [9.0, 7.0, 5.0, 2.0]},
        {"label": "b", "iterations": it, "success_rate": [0.1, 0.2, 0.3, 0.4], "e_mean_mm": [1.0, 1.0, 1.0, 1.0]},
    ]
    plot_err_trials(series, tmp_path / "e.png")
    (fig,) = drawn
    ax, ax_err = fig.axes
    np.testing.assert_array_equal(ax.lines[0].get_xydata(), np.c_[it, [0.0, 50.0, 85.0, 100.0]])
    np.testing.assert_array_equal(ax.lines[1].get_xydata(), np.c_[it, [10.0, 20.0, 30.0, 40.0]])
    (err_line,) = ax_err.lines  # series b never reaches 80 %: no error curve
    np.testing.assert_array_equal(err_line.get_ydata(), [np.nan, np.nan, 5.0, 2.0])
    assert err_line.get_color() == "red"
    assert ax.get_xlabel() == "training iteration" and ax.get_ylabel() == "successful trials (%)"
    assert ax_err.get_ylabel() == r"mean error $e_{mean}$ (mm)"
    assert legend_texts(ax) == ["successful trials, a", "mean error, a", "successful trials, b"]


def test_err_std_draws_each_target_mean_and_sigma_and_skips_the_empty_ones(drawn, tmp_path):
    per = [
        {"label": "it 300", "targets": {"0": {"e_mean_mm": 3.0, "sigma_mm": 1.0, "n": 4}, "1": {"e_mean_mm": 5.0,
         "sigma_mm": 0.5, "n": 3}, "2": {"e_mean_mm": math.nan, "sigma_mm": math.nan, "n": 0}}},
        {"label": "it 600", "targets": {"0": {"e_mean_mm": 2.0, "sigma_mm": 0.2, "n": 5}}},
    ]  # fmt: skip
    plot_err_std(per, tmp_path / "s.png")
    (ax,) = drawn[0].axes
    first, second = ax.containers  # one errorbar per series, offset either side of the target's tick
    np.testing.assert_allclose(first.lines[0].get_xydata(), [[-0.15, 3.0], [0.85, 5.0]])
    np.testing.assert_allclose(second.lines[0].get_xydata(), [[0.15, 2.0]])
    bars = first.lines[2][0].get_segments()
    np.testing.assert_allclose([seg[:, 1] for seg in bars], [[2.0, 4.0], [4.5, 5.5]])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "1", "2"]
    assert ax.get_xlabel() == "target index" and ax.get_ylabel().endswith("(mm)")
    assert legend_texts(ax) == ["it 300", "it 600"]


def test_firing_draws_every_spike_at_its_time_and_the_bundle_borders(drawn, tmp_path):
    steps, neurons = np.array([0, 10, 799, 400]), np.array([0, 25, 99, 60])
    bundles = [("xdot1", 0, 20), ("xdot2", 20, 40), ("theta1", 40, 80), ("thetadot1", 80, 100)]
    plot_firing(steps, neurons, bundles, 0.5, tmp_path / "f.png", iteration_ms=80.0)
    (ax,) = drawn[0].axes
    (raster,) = ax.collections
    np.testing.assert_array_equal(raster.get_offsets(), np.c_[steps * 0.5, neurons])
    borders = sorted({line.get_ydata()[0] for line in ax.lines if line.get_xdata()[0] == 0.0})
    assert borders == [-0.5, 19.5, 39.5, 79.5, 99.5]
    iteration_lines = sorted(line.get_xdata()[0] for line in ax.lines if line.get_linestyle() == ":")
    assert iteration_lines == [80.0, 160.0, 240.0, 320.0, 400.0]  # spikes end at 400 ms
    assert ax.get_xlim() == (0.0, 400.0) and ax.get_ylim() == (-0.5, 99.5)
    assert [t.get_text() for t in ax.get_yticklabels()] == [r"$\dot x_{1}$", r"$\dot x_{2}$", r"$\theta_{1}$",
                                                            r"$\dot\theta_{1}$"]  # fmt: skip
    assert ax.get_xlabel() == "time (ms)" and ax.get_ylabel() == "neuron bundle"


def test_weights_draws_each_snapshot_transposed_on_one_colour_scale(drawn, tmp_path):
    rng = np.random.default_rng(0)
    snaps = [(300, rng.uniform(0, 0.4, (6, 4))), (600, rng.uniform(0, 0.9, (6, 4)))]
    plot_weights(snaps, [("xdot1", 0, 3), ("theta1", 3, 6)], [("thetadot1", 6, 8), ("thetadot2", 8, 10)],
                   tmp_path / "w.png")  # fmt: skip
    fig = drawn[0]
    panels = [ax for ax in fig.axes if ax.images]
    assert len(panels) == 2
    vmax = max(float(w.max()) for _, w in snaps)
    for ax, (iteration, w) in zip(panels, snaps):
        (image,) = ax.images
        np.testing.assert_array_equal(image.get_array(), w.T)  # inputs along x, outputs along y
        assert image.get_clim() == (0.0, vmax)
        assert ax.get_title() == f"iteration {iteration} (max {w.max():.2f})"
        assert ax.get_xlabel() == "sensory (input) bundle"
        assert [line.get_xdata()[0] for line in ax.lines if line.get_color() == "white"][:1] == [2.5]
    assert panels[0].get_ylabel() == "motor (output) bundle"
    colourbar = next(ax for ax in fig.axes if not ax.images and ax.get_ylabel())
    assert colourbar.get_ylabel() == f"excitatory weight, 0 to {vmax:g} (model current units)"


def test_servo_2d_draws_the_path_the_straight_line_the_arm_and_the_directions_in_mm(drawn, tmp_path):
    path = np.array([[0.10, 0.30], [0.12, 0.29], [0.15, 0.27], [0.20, 0.25]])
    target = np.array([0.21, 0.25])
    v_d = np.array([[1.0, -0.5], [1.0, -0.6], [1.0, -0.4]])
    arm = np.array([[0.0, 0.0], [0.05, 0.2], [0.10, 0.30]])
    other = np.array([[0.10, 0.30], [0.21, 0.26]])
    plot_servo_2d(path, target, v_d, 2 * v_d, tmp_path / "p.png", arm_points=arm, others=[("pinv", other)])
    (ax,) = drawn[0].axes
    lines = {labelled(line): line.get_xydata() for line in ax.lines}
    np.testing.assert_allclose(lines["end-effector path"], 1e3 * path)
    np.testing.assert_allclose(lines[r"straight line $x_i \to x_d$"], 1e3 * np.array([path[0], target]))
    np.testing.assert_allclose(lines["arm at start"], 1e3 * arm)
    np.testing.assert_allclose(lines["pinv"], 1e3 * other)
    np.testing.assert_allclose(lines[r"start $x_i$"], 1e3 * path[:1])
    np.testing.assert_allclose(lines[r"target $x_d$"], 1e3 * target[None])
    desired, achieved = ax.collections  # quivers: one arrow per step (k = 3 < 15), at the path, unit length
    np.testing.assert_allclose(desired.get_offsets(), 1e3 * path[:3])
    directions = np.c_[desired.U, desired.V]
    np.testing.assert_allclose(directions / np.linalg.norm(directions, axis=1)[:, None],
                               v_d / np.linalg.norm(v_d, axis=1)[:, None])  # fmt: skip
    np.testing.assert_allclose(np.c_[achieved.U, achieved.V], directions)  # same direction, any speed
    assert ax.get_xlabel() == "x (mm)" and ax.get_ylabel() == "y (mm)"
    assert ax.get_title() == "planar servoing, end-effector path: final error 10.00 mm"
    assert set(legend_texts(ax)) >= {"end-effector path", "pinv", r"target $x_d$", "arm at start"}


def test_summation_draws_the_decoded_values_that_were_not_silent_and_the_ideal_line(drawn, tmp_path):
    true = np.array([0.0, 0.5, 1.0, 1.5])
    decoded = np.array([0.1, np.nan, 0.9, 1.6])
    plot_summation([("joint", true, decoded)], tmp_path / "s.png")
    (ax,) = drawn[0].axes
    points, ideal = ax.lines
    np.testing.assert_array_equal(points.get_xydata(), [[0.0, 0.1], [1.0, 0.9], [1.5, 1.6]])
    np.testing.assert_array_equal(ideal.get_xydata(), [[0.0, 0.0], [1.5, 1.5]])
    assert ax.get_title() == "joint" and legend_texts(ax) == ["decoded", "ideal"]
    assert ax.get_xlabel() == "true $n_1 + n_2$" and ax.get_ylabel() == "decoded $n_{sum}$"


def test_stdp_draws_each_window_on_its_dt_axis(drawn, tmp_path):
    plot_stdp([("sym", lambda dt: np.exp(-np.abs(dt) / 10.0))], [("anti", lambda dt: float(np.sign(dt)))], 50.0,
                tmp_path / "w.png")  # fmt: skip
    ax_a, ax_b = drawn[0].axes
    dt = np.linspace(-50.0, 50.0, 601)
    np.testing.assert_allclose(ax_b.lines[0].get_xydata(), np.c_[dt, np.exp(-np.abs(dt) / 10.0)])
    np.testing.assert_array_equal(ax_a.lines[0].get_ydata(), np.sign(dt))  # a scalar callable, vectorised
    assert ax_a.get_xlim() == (-50.0, 50.0)
    assert ax_b.get_xlabel() == r"$\Delta t = t_{post} - t_{pre}$ (ms)" and legend_texts(ax_b) == ["sym"]


def test_stdp_windows_draw_the_config_rule_for_each_tau2_and_amplitude_pair(drawn, tmp_path):
    s, tau1 = 0.01, 20.0
    plots.plot_stdp_windows({"s": s, "tau1_ms": tau1, "window_ms": 40.0}, tmp_path / "w.png")
    antisymmetric, symmetric = drawn[0].axes
    dt = np.linspace(-40.0, 40.0, 601)
    inside = np.abs(dt) <= 30.0  # the rule's own window: no change past 30 ms
    expected = {f"tau2 = {t:g} ms": s * (1 - (dt / tau1) ** 2) * np.exp(-np.abs(dt) / t) for t in (10, 18, 30)}
    expected["tau2 = 18 ms, printed exp(+|dt|/tau2)"] = s * (1 - (dt / tau1) ** 2) * np.exp(np.abs(dt) / 18.0)
    for label, dw in expected.items():
        (line,) = [line for line in symmetric.lines if line.get_label() == label]
        np.testing.assert_allclose(line.get_xydata(), np.c_[dt, np.where(inside, dw, 0.0)], atol=1e-15)
    for (s_a, s_b), line in zip([(s, s), (s / 2, s), (s, s / 2)], antisymmetric.lines):
        dw = np.where(dt <= 0, -s_a * np.exp(-np.abs(dt) / 20.0), s_b * np.exp(-dt / 20.0))
        assert line.get_label() == f"S_a = {s_a:g}, S_b = {s_b:g}"
        np.testing.assert_allclose(line.get_ydata(), np.where(inside, dw, 0.0), atol=1e-15)
    assert symmetric.get_title() == "(b) symmetric STDP" and antisymmetric.get_title() == "(a) antisymmetric STDP"


@pytest.mark.parametrize("dims", [2, 3])
def test_babbling_draws_the_marker_path_in_the_camera_frame(drawn, tmp_path, dims):
    p = np.random.default_rng(dims).uniform(-0.2, 0.6, (50, dims))
    plot_babbling(p, tmp_path / "b.png")
    (ax,) = drawn[0].axes
    (line,) = ax.lines
    if dims == 3:
        np.testing.assert_array_equal(np.array(line.get_data_3d()).T, p)
        assert ax.get_zlabel() == "x3 (depth, m)"
    else:
        np.testing.assert_array_equal(line.get_xydata(), p)
        assert ax.yaxis_inverted()  # image coordinates: x2 grows downwards
    assert ax.get_xlabel() == "x1 (m, camera frame)" and ax.get_ylabel() == "x2 (m, camera frame)"
    assert ax.get_title() == "motor babbling seen by the camera (50 samples)"


def test_velocity_comparison_draws_both_velocities_of_each_axis_in_the_window(drawn, tmp_path):
    t = np.arange(0.0, 20.0, 0.5)
    camera = np.c_[np.sin(t), np.cos(t)]
    encoder = camera + 0.01
    plot_velocity_comparison(t, camera, encoder, tmp_path / "v.png", window_s=12.0)
    axes = drawn[0].axes
    shown = t <= 12.0
    for k, ax in enumerate(axes):
        cam, enc = ax.lines
        np.testing.assert_array_equal(cam.get_xydata(), np.c_[t[shown], camera[shown, k]])
        np.testing.assert_array_equal(enc.get_xydata(), np.c_[t[shown], encoder[shown, k]])
        assert ax.get_ylabel() == f"dx{k + 1}/dt (m/s)"
    assert legend_texts(axes[0]) == ["camera (filtered)", "encoders x J"] and axes[-1].get_xlabel() == "time (s)"


def test_error_traces_draw_every_run_on_a_log_axis_with_the_success_line(drawn, tmp_path):
    runs = [(np.array([0.0, 0.1, 0.2]), np.array([40.0, 10.0, 2.0])), (np.array([0.0, 0.1]), np.array([30.0, 1.5]))]
    plot_error_traces({"dmsnn": runs, "pinv": runs[:1]}, 3.0, tmp_path / "e.png")
    left, right = drawn[0].axes
    for (t, e), line in zip(runs, left.lines):
        np.testing.assert_array_equal(line.get_xydata(), np.c_[t, e])
    assert left.lines[-1].get_ydata()[0] == 3.0 and legend_texts(left) == ["3 px"]
    assert left.get_yscale() == "log" and left.get_ylabel() == r"$\|e_x\|$ (px)" and left.get_xlabel() == "time (s)"
    assert left.get_title() == "dmsnn: 2 runs" and right.get_title() == "pinv: 1 runs"


def test_sweep_draws_each_mean_and_its_spread_against_the_grid_key(drawn, tmp_path):
    means, sds = np.array([1.0, np.nan, 3.0]), np.array([0.1, 0.2, 0.3])
    plot_sweep("network.n", ["10", "20", "40"], [("e_mean_mm", {"": (means, sds)})], tmp_path / "s.png")
    (ax,) = drawn[0].axes
    (bars,) = ax.containers
    np.testing.assert_array_equal(bars.lines[0].get_xydata(), [[10.0, 1.0], [40.0, 3.0]])  # the NaN mean left out
    np.testing.assert_allclose([seg[:, 1] for seg in bars.lines[2][0].get_segments()], [[0.9, 1.1], [2.7, 3.3]])
    assert ax.get_title() == "e_mean_mm" and ax.get_xlabel() == "network.n"


def test_adaptation_draws_the_running_success_and_the_time_of_each_target(drawn, tmp_path):
    success = [False, True, True, False, True, True, True]
    times = [np.nan, 1.2, 0.8, np.nan, 0.9, 0.7, 0.6]
    plot_adaptation({"camera turned": {"adapting": (success, times)}}, tmp_path / "a.png", window=3)
    left, right = drawn[0].axes
    s = np.array(success, float)
    running = [s[max(0, k - 2) : k + 1].mean() for k in range(len(s))]
    np.testing.assert_allclose(left.lines[0].get_xydata(), np.c_[np.arange(1, 8), running])
    np.testing.assert_array_equal(right.lines[0].get_ydata(), times)
    assert left.get_ylabel() == "camera turned\nsuccess" and right.get_ylabel() == "time (s)"
    assert legend_texts(left) == ["adapting"] and left.get_xlabel() == "target"
