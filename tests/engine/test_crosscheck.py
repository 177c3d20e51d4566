"""The Brian2 reference backend against the default engine, spike for spike and weight for weight (crosscheck)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from networks import tiny_spec

from dmsnn.cli import main
from dmsnn.config import load_config
from dmsnn.engine import Raster, available_backends
from dmsnn.experiments.crosscheck import compare_rasters, crosscheck
from dmsnn.settings_tree import load_settings


def raster(pairs):
    steps, neurons = zip(*pairs) if pairs else ((), ())
    return Raster(np.array(steps, dtype=np.int64), np.array(neurons, dtype=np.int64))


def test_compare_rasters_counts_shared_pairs_and_finds_the_first_difference():
    a = raster([(0, 1), (3, 2), (5, 0), (9, 4)])
    b = raster([(0, 1), (3, 2), (6, 0), (9, 4)])
    r = compare_rasters(a, b)
    assert r["spike_match_fraction"] == pytest.approx(3 / 5)  # 3 shared of 5 distinct pairs
    assert r["first_divergence_step"] == 5
    assert r["first_diverging_spike"] == {"step": 5, "neuron": 0, "only_in": "numba"}
    same = compare_rasters(a, a)
    assert same["spike_match_fraction"] == 1.0 and same["first_divergence_step"] is None
    assert compare_rasters(raster([]), raster([]))["spike_match_fraction"] == 1.0


@pytest.mark.brian2
@pytest.mark.parametrize(
    "preset,overrides,seconds,targets",
    [
        ("planar2dof", [], 10.0, 2),
        ("planar2dof", ["network.layout=conjunctive"], 10.0, 2),
        ("planar2dof-lif", ["network.layout=conjunctive"], 10.0, 2),  # LIF kernels (separate layout: docs/engine.md)
        pytest.param("ur3-spatial", [], 3.0, 2, marks=pytest.mark.slow),  # 3 s: Brian2 runs 8736 neurons slowly
    ],
)
def test_brian2_matches_the_engine_spike_for_spike(preset, overrides, seconds, targets):
    """The issue's bar: >= 0.999 of spikes shared over ``seconds`` of control-like input with trained weights (10 s
    in the issue; `dmsnn crosscheck` runs that), and weights within 1e-6 after 200 training iterations. Measured:
    identical (the schemes are written in the same IEEE order), so the test asks for that and the bar both."""
    r = crosscheck(load_config(preset, overrides), seconds=seconds, iterations=200, targets=targets)
    c, t = r["control"], r["training"]
    assert c["spikes"]["numba"] > 1000  # a busy network, not a silent one
    assert c["spike_match_fraction"] >= 0.999
    assert t["weight_max_abs_diff"] <= 1e-6
    assert c["first_divergence_step"] is None and t["weight_max_abs_diff"] == 0.0
    assert r["servo"]["numba"] == r["servo"]["brian2"]
    assert r["servo"]["numba"]["success_rate"] == 1.0


@pytest.mark.brian2
@pytest.mark.slow
def test_brian2_cython_target_matches_too(tmp_path):
    """Compiled code (strict IEEE flags) agrees as the numpy target does; through the command line."""
    out = tmp_path / "xc.json"
    argv = ["crosscheck", "planar2dof", "--json", str(out), "--seconds", "2", "--iterations", "20", "--targets", "1"]
    assert main([*argv, "--target", "cython"]) == 0
    r = json.loads(out.read_text())
    assert r["brian2_target"] == "cython"
    assert r["control"]["spike_match_fraction"] == 1.0 and r["training"]["weight_max_abs_diff"] == 0.0


@pytest.mark.parametrize(
    "flags,message",
    [
        (["--iterations", "0"], "--iterations must be an integer in [1, 100000]"),
        (["--iterations", "5000"], "at most training.iterations (3000)"),
        (["--target", "gpu"], "--target must be one of ['numpy', 'cython']"),
        (["--seconds", "0"], "--seconds must be a number in (0.001, 600.0]"),
    ],
)
def test_crosscheck_flags_are_checked_before_any_work(tmp_path, capsys, flags, message):
    out = tmp_path / "xc.json"
    assert main(["crosscheck", "planar2dof", "--json", str(out), *flags]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_missing_brian2_is_a_clear_error(monkeypatch):
    import dmsnn.engine as engine
    from dmsnn.engine import BackendUnavailable, make_simulator

    real = engine.find_spec
    monkeypatch.setattr(engine, "find_spec", lambda name: None if name == "brian2" else real(name))
    assert "brian2" not in engine.available_backends()
    with pytest.raises(BackendUnavailable, match=r'backend .brian2. needs brian2: pip install -e "\.\[reference\]"'):
        make_simulator(tiny_spec(), backend="brian2")


def test_engine_config_keys_are_checked_and_chosen(tmp_path):
    from dmsnn.errors import ConfigError
    from dmsnn.training import train

    with pytest.raises(ConfigError, match=r"engine.backend must be one of \['numba', 'brian2'\], got 'nest'"):
        load_config("planar2dof", ["engine.backend=nest"])
    with pytest.raises(ConfigError, match=r"engine.brian2.target must be one of \['numpy', 'cython'\]"):
        load_config("planar2dof", ["engine.brian2.target=cpp"])
    if "brian2" in available_backends():  # the backend checks its argument against the same declaration
        from dmsnn.engine import make_simulator
        from dmsnn.tools.engine_bench import network_and_stimuli

        _, spec, _ = network_and_stimuli(load_config("planar2dof"), 2, 2, 1)
        with pytest.raises(ConfigError, match=r"engine.brian2.target must be one of \['numpy', 'cython'\]"):
            make_simulator(spec, backend="brian2", target="cpp")
    if "brian2" in available_backends():  # training on the reference backend gives the default engine's weights
        cfg = ["training.iterations=30", "training.checkpoint_every=30"]
        ref = train(load_settings("planar2dof", [*cfg, "engine.backend=brian2"])).model
        default = train(load_settings("planar2dof", cfg)).model
        np.testing.assert_array_equal(ref.weights.exc, default.weights.exc)
        assert ref.settings.get("engine.backend") == "brian2"
