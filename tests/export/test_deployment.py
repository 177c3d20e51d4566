"""The deployment check (docs/export.md): the exported NIR file run by Spyx in dmsnn's servo loop. Spyx's way of
stepping a LIF differs from NIR's equations; the runner must hand Spyx a graph that, stepped Spyx's way, is NIR's
network: checked against a plain NumPy loop of NIR's equations stepped as Spyx steps them."""

from __future__ import annotations

import sys

import numpy as np
import pytest

nir = pytest.importorskip("nir", reason='the export extra is not installed: pip install -e ".[export]"')
pytest.importorskip("spyx", reason='the deploy extra (Spyx) is not installed: pip install -e ".[deploy]"')

from dmsnn.cli import main  # noqa: E402
from dmsnn.engine import Raster  # noqa: E402
from dmsnn.experiments.deployment import deployment_check  # noqa: E402
from dmsnn.export import export_nir, read_nir_graph  # noqa: E402
from dmsnn.export.nir_import import parse_map  # noqa: E402
from dmsnn.export.spyx_runner import SpyxRunner  # noqa: E402
from dmsnn.settings_tree import load_settings  # noqa: E402
from dmsnn.training import train  # noqa: E402


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    model = train(load_settings("planar2dof-lif", ["training.iterations=200"])).model
    out = tmp_path_factory.mktemp("deploy") / "map.nir"
    export_nir(model, out)
    return model, out


def nir_stepped_as_spyx_steps(graph, external_per_s: np.ndarray, n_steps: int, dt_s: float) -> Raster:
    """NIR's LIF equations, tau dv/dt = (v_leak - v) + r I with impulse synapses, stepped the way Spyx steps its LIF
    (one Euler step per dt, the spike of the state before the step, reset by subtracting v_threshold - v_leak), in
    float32 as Spyx computes: the reference the runner must reproduce."""
    n = graph.nodes
    f = np.float32
    lif_in, lif_out = n["input_neurons"], n["output_neurons"]
    beta_in, beta_out = (f(1) - f(dt_s) / lif.tau.astype(f) for lif in (lif_in, lif_out))
    g_in, g_out = (lif.r / lif.tau for lif in (lif_in, lif_out))
    thr_in, thr_out = (lif.v_threshold - lif.v_leak for lif in (lif_in, lif_out))
    w = (g_out[:, None] * (n["excitatory"].weight + n["inhibitory"].weight)).astype(f)
    lat = (g_out[:, None] * n["lateral"].weight).astype(f)
    bias = (dt_s * g_out * n["excitatory"].bias).astype(f)
    x_in = (dt_s * g_in * external_per_s).astype(f)
    v_in, v_out = np.zeros(len(thr_in), f), np.zeros(len(thr_out), f)
    steps, neurons = [], []
    for t in range(n_steps):
        s_in, s_out = (v_in > thr_in).astype(f), (v_out > thr_out).astype(f)
        v_in = beta_in * v_in + x_in - s_in * thr_in.astype(f)
        v_out = beta_out * v_out + (w @ s_in + bias) + lat @ s_out - s_out * thr_out.astype(f)
        fired = np.flatnonzero(np.concatenate([s_in, s_out]))
        steps += [t] * len(fired)
        neurons += fired.tolist()
    return Raster(np.array(steps), np.array(neurons))


def test_spyx_runs_nirs_equations_of_the_exported_file(exported) -> None:
    model, path = exported
    graph = read_nir_graph(path)
    runner = SpyxRunner(parse_map(path, graph), model.spec.timing.dt_ms)
    rng = np.random.default_rng(3)
    spec = model.spec
    for _ in range(3):
        values = {b.name: rng.uniform(-1, 1, (1, b.n_values)) for b in spec.inputs}
        ext = np.concatenate([spec.input_currents(values)[0], spec.bias_currents()])
        runner.reset()
        got = runner.run(ext, 60)
        want = nir_stepped_as_spyx_steps(graph, 1e3 * ext[: spec.n_inputs], 60, 1e-3)
        a, b = set(zip(got.steps, got.neurons)), set(zip(want.steps, want.neurons))
        assert len(a) > 50 and len(a & b) / len(a | b) > 0.99


def test_the_runner_keeps_its_state_between_runs_and_leaves_the_graph_alone(exported) -> None:
    model, path = exported
    graph = read_nir_graph(path)
    edges = list(graph.edges)
    runner = SpyxRunner(parse_map(path, graph), model.spec.timing.dt_ms)
    assert graph.edges == edges and sorted(graph.nodes) == sorted(nir.read(path).nodes)
    ext = np.full(model.spec.n_neurons, 0.5)
    runner.reset()
    whole = runner.run(ext, 40)
    runner.reset()
    first, second = runner.run(ext, 25), runner.run(ext, 15)
    assert np.array_equal(whole.steps, np.concatenate([first.steps, second.steps + 25]))
    assert np.array_equal(whole.neurons, np.concatenate([first.neurons, second.neurons]))


def test_deployment_check_servos_both_and_compares_spikes(exported) -> None:
    model, path = exported
    result = deployment_check(path, targets=2, seed=300)
    own, spyx = result["servo"]["dmsnn"], result["servo"]["spyx"]
    assert own["n_trials"] == spyx["n_trials"] == 2
    assert own["controller"] == "dmsnn" and spyx["controller"] == "spyx"
    assert result["gaps"]["success_rate"] == spyx["success_rate"] - own["success_rate"]
    assert spyx["activity"]["per_control_period"]["spikes"] > 0
    counts = result["bundle_spikes_same_input"]
    assert set(counts) == {b.name for b in model.spec.bundles}
    assert all(c["dmsnn"] > 0 and c["spyx"] > 0 for c in counts.values())
    assert any("refractory" in line for line in result["approximations"])


def test_deploycheck_without_spyx_says_how_to_install_it(exported, monkeypatch, capsys, tmp_path) -> None:
    monkeypatch.setitem(sys.modules, "spyx", None)
    monkeypatch.setitem(sys.modules, "spyx.nir", None)
    out = tmp_path / "c.json"
    assert main(["deploycheck", str(exported[1]), "--json", str(out)]) == 2
    assert 'pip install -e ".[deploy]"' in capsys.readouterr().err and not out.exists()
