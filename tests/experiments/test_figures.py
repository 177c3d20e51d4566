"""Paper figures: each plot writes a readable PNG atomically and tolerates NaN errors."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import matplotlib.image as mpimg
import numpy as np
import pytest

from dmsnn.experiments.evaluate import plot_servo_2d
from dmsnn.experiments.network_figures import plot_firing, plot_weights, pretty_bundle_name
from dmsnn.experiments.planar2dof import plot_err_std, plot_err_trials
from dmsnn.tuning.plots import plot_stdp

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def check_png(p: Path, expected: Path) -> None:
    assert isinstance(p, Path)
    assert p == expected
    data = p.read_bytes()
    assert len(data) > 1000
    assert data[:8] == PNG_MAGIC
    img = mpimg.imread(p)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    # not a blank canvas
    assert float(np.ptp(img[..., :3])) > 0.1
    # atomic write leaves only the final file behind
    assert sorted(x.name for x in p.parent.iterdir()) == [p.name]


def err_series() -> list[dict]:
    it = [0, 100, 200, 300, 400, 500]
    return [
        {
            "label": "b = 0.15",
            "iterations": it,
            "success_rate": [0.0, 0.3, 0.85, 0.9, 1.0, 1.0],
            "e_mean_mm": [math.nan, 9.0, 5.0, 3.5, math.nan, 2.0],
            "linestyle": "-",
        },
        {
            "label": "b = 0.1",
            "iterations": it,
            "success_rate": [0.0, 0.1, 0.5, 0.82, 0.9, 0.95],
            "e_mean_mm": [math.nan] * 2 + [7.0, 4.0, 3.0, 2.8],
            "linestyle": ":",
        },
        {
            "label": "b = 0.2",
            "iterations": it,
            "success_rate": [0.0, 0.2, 0.4, 0.6, 0.7, 0.75],
            "e_mean_mm": [math.nan] * 6,
        },  # never above 80 %: no red curve, default linestyle
    ]


def test_err_trials(tmp_path: Path) -> None:
    out = tmp_path / "err_trials.png"
    check_png(plot_err_trials(err_series(), out), out)


def test_err_trials_all_nan_and_empty(tmp_path: Path) -> None:
    s = [{"label": "b", "iterations": [1, 2], "success_rate": [math.nan, 1.0], "e_mean_mm": [math.nan, math.nan]}]
    out = tmp_path / "a.png"
    check_png(plot_err_trials(s, out), out)


def test_err_trials_length_mismatch(tmp_path: Path) -> None:
    s = [{"label": "b", "iterations": [1, 2], "success_rate": [1.0], "e_mean_mm": [1.0, 2.0]}]
    with pytest.raises(ValueError):
        plot_err_trials(s, tmp_path / "x.png")
    assert list(tmp_path.iterdir()) == []


def test_err_std(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    per = []
    for label in ("iteration 300", "iteration 600"):
        t = {
            str(i): {"e_mean_mm": float(rng.uniform(1, 6)), "sigma_mm": float(rng.uniform(0, 2)), "n": 10}
            for i in range(12)
        }
        per.append({"label": label, "targets": t})
    per[0]["targets"]["3"] = {"e_mean_mm": math.nan, "sigma_mm": math.nan, "n": 0}
    per[1]["targets"].pop("7")
    out = tmp_path / "err_std.png"
    check_png(plot_err_std(per, out), out)


def test_firing(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    bundles = [("dx", 0, 20), ("dy", 20, 40), ("theta1", 40, 60), ("dtheta1", 60, 80), ("dtheta2", 80, 100)]
    steps = rng.integers(0, 800, size=3000)
    neurons = rng.integers(0, 100, size=3000)
    out = tmp_path / "firing.png"
    check_png(plot_firing(steps, neurons, bundles, 0.5, out, iteration_ms=80.0), out)


def test_firing_no_spikes(tmp_path: Path) -> None:
    out = tmp_path / "f.png"
    p = plot_firing(np.array([], dtype=int), np.array([], dtype=int), [("a", 0, 5), ("b", 5, 10)], 1.0, out)
    assert p.read_bytes()[:8] == PNG_MAGIC


def test_weights(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    ins = [("dx", 0, 15), ("dy", 15, 30), ("theta1", 30, 40), ("theta2", 40, 50)]
    outs = [("dtheta1", 50, 60), ("dtheta2", 60, 70)]  # global indices: shifted to W columns
    snaps = [(3000, rng.uniform(0, 0.5, (50, 20))), (6000, rng.uniform(0, 1.0, (50, 20)))]
    snaps[1][1][0, 0] = np.nan
    out = tmp_path / "weights.png"
    check_png(plot_weights(snaps, ins, outs, out), out)


def test_weights_bad_bundles(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        plot_weights([(1, np.zeros((4, 3)))], [("a", 0, 5)], [("b", 0, 3)], tmp_path / "w.png")


def test_stdp(tmp_path: Path) -> None:
    def sym(tau2: float):
        return lambda dt: 0.005 * (1 - (dt / 20.0) ** 2) * np.exp(-np.abs(dt) / tau2)

    def asym(sa: float, sb: float):
        return lambda dt: np.where(dt >= 0, sa * np.exp(-dt / 10.0), -sb * np.exp(dt / 10.0))

    def scalar_only(dt: float) -> float:  # not vectorised: must still work
        return math.exp(-abs(float(dt)) / 5.0) * (1.0 if float(dt) > 0 else -1.0) * 0.004

    out = tmp_path / "stdp.png"
    p = plot_stdp(
        [(r"$\tau_2 = 10$ ms", sym(10.0)), (r"$\tau_2 = 18$ ms", sym(18.0))],
        [(r"$S_a = S_b = 0.005$", asym(0.005, 0.005)), ("scalar", scalar_only)],
        60.0,
        out,
    )
    check_png(p, out)


def test_servo_2d(tmp_path: Path) -> None:
    k = 120
    s = np.linspace(0, 1, k)[:, None]
    start, target = np.array([0.30, 0.10]), np.array([0.20, 0.25])
    path = start + s * (target - start) + 0.01 * np.sin(6 * np.pi * s) * np.array([1.0, 0.5])
    v_ach = np.diff(path, axis=0) / 0.05
    v_des = np.repeat(((target - start) / np.linalg.norm(target - start))[None, :], k - 1, axis=0)
    v_des[5] = 0.0  # zero vector must not produce NaN arrows
    arm = np.array([[0.0, 0.0], [0.2, 0.05], [0.28, 0.08], [0.30, 0.10]])
    out = tmp_path / "servo_2d.png"
    check_png(plot_servo_2d(path, target, v_des, v_ach, out, arm_points=arm), out)
    out2 = tmp_path / "sub" / "servo_short.png"
    p = plot_servo_2d(path[:5], target, v_des[:4], v_ach[:4], out2)
    check_png(p, out2)
    out3 = tmp_path / "two" / "servo_two_layouts.png"
    straight = start + s * (target - start)
    check_png(
        plot_servo_2d(path, target, v_des, v_ach, out3, label="separate", others=[("conjunctive", straight)]), out3
    )
    alone = tmp_path / "one" / "servo_one_layout.png"
    plot_servo_2d(path, target, v_des, v_ach, alone, label="separate")
    purple = np.array(matplotlib.colors.to_rgb("tab:purple"))
    near = [np.abs(mpimg.imread(f)[..., :3] - purple).max(axis=-1) < 0.05 for f in (out3, alone)]
    assert near[0].sum() > 50 and near[1].sum() == 0  # the second run is drawn in its own colour


def test_overwrite_is_atomic(tmp_path: Path) -> None:
    out = tmp_path / "e.png"
    plot_err_trials(err_series(), out)
    first = out.read_bytes()
    plot_err_trials(err_series()[:1], out)
    assert out.read_bytes() != first
    assert [x.name for x in tmp_path.iterdir()] == ["e.png"]


def test_no_pyplot_state() -> None:
    import sys

    if "matplotlib.pyplot" in sys.modules:
        import matplotlib.pyplot as plt

        assert plt.get_fignums() == []


def test_bundle_names_are_typeset():
    assert pretty_bundle_name("thetadot1") == r"$\dot\theta_{1}$"
    assert pretty_bundle_name("xdot2 (whitened)") == r"$\dot x_{2}$ (whitened)"
    assert pretty_bundle_name("theta1_theta2_dir") == r"$\theta_{1}$×$\theta_{2}$×dir"
    assert pretty_bundle_name("n_sum") == "n_sum"  # not a differential-map name: unchanged
