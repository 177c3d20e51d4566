"""NIR export and import (dmsnn.export, docs/export.md): the graph's round trip through nir.write / nir.read is
exact, dmsnn's own file comes back as the same model and servo, another tool's graph of the same shape is read,
an Izhikevich model is refused, and every damaged file is refused naming the node, with nothing written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

nir = pytest.importorskip("nir", reason='the export extra is not installed: pip install -e ".[export]"')
h5py = pytest.importorskip("h5py", reason='the export extra is not installed: pip install -e ".[export]"')

from dmsnn.cli import main  # noqa: E402
from dmsnn.errors import ModelFileError  # noqa: E402
from dmsnn.export import export_nir, read_nir_model, sidecar_path, to_nir  # noqa: E402
from dmsnn.export.nir_export import EDGES  # noqa: E402
from dmsnn.modelio import load_model, save_model  # noqa: E402
from dmsnn.settings_tree import load_settings  # noqa: E402
from dmsnn.training import train  # noqa: E402
from dmsnn.worlds import servo_report  # noqa: E402

SERVO = {"targets": 2, "repeats": 1, "seed": 300}


@pytest.fixture(scope="module")
def lif_model():
    return train(load_settings("planar2dof-lif", ["training.iterations=60"])).model


@pytest.fixture(scope="module")
def exported(lif_model, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("nir") / "map.nir"
    export_nir(lif_model, out)
    return out


def _copy(exported: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "map.nir"
    shutil.copy(exported, dst)
    shutil.copy(sidecar_path(exported), sidecar_path(dst))
    return dst


def _arrays(node) -> dict[str, np.ndarray]:
    fields = ("tau", "r", "v_leak", "v_threshold", "v_reset", "weight", "bias")
    return {f: np.asarray(getattr(node, f)) for f in fields if hasattr(node, f)}


def test_nir_read_round_trip_is_exact(lif_model, exported) -> None:
    graph, back = to_nir(lif_model), nir.read(exported)
    assert sorted(back.nodes) == sorted(graph.nodes) and back.edges == list(EDGES)
    for name, node in graph.nodes.items():
        assert type(back.nodes[name]) is type(node)
        want, got = _arrays(node), _arrays(back.nodes[name])
        assert want.keys() == got.keys()
        for field, value in want.items():
            assert got[field].dtype == value.dtype and np.array_equal(got[field], value), (name, field)
    spec = lif_model.spec
    assert graph.nodes["excitatory"].weight.shape == (spec.n_outputs, spec.n_inputs)
    assert np.array_equal(graph.nodes["excitatory"].weight, lif_model.weights.exc.T * spec.timing.dt_ms)
    assert np.array_equal(graph.nodes["output_neurons"].tau, np.full(spec.n_outputs, 5e-3))


def test_the_sidecar_describes_encoder_decoder_and_what_nir_lacks(lif_model, exported) -> None:
    side = json.loads(sidecar_path(exported).read_text())
    spec = lif_model.spec
    assert side["control"]["period_ms"] == 20.0 and side["layout"] == "separate"
    assert [b["bundle"] for b in side["encoder"]["inputs"]] == [b.name for b in spec.inputs]
    first = side["encoder"]["inputs"][0]
    assert first["neurons"] == [0, spec.inputs[0].size]
    assert np.allclose(first["codes"][0]["centers"], spec.inputs[0].codes[0].centers)
    assert side["decoder"]["outputs"][-1]["neurons"][1] == spec.n_outputs
    assert side["not_in_nir"]["t_ref_ms"] == {"input_neurons": 1.0, "output_neurons": 2.0}
    assert any("refractory" in line for line in side["approximations"])


def test_dmsnn_reads_its_own_file_back_as_the_same_model(lif_model, exported) -> None:
    back = read_nir_model(exported)
    assert back.settings == lif_model.settings and back.ranges == lif_model.ranges
    assert np.array_equal(back.weights.exc, lif_model.weights.exc)
    assert np.array_equal(back.weights.inh, lif_model.weights.inh)
    a, b = servo_report(lif_model, servo=SERVO).summary(), servo_report(back, servo=SERVO).summary()
    assert a["final_error_mm"] == b["final_error_mm"] and a["activity"] == b["activity"]


def test_import_command_writes_a_model_that_servos(exported, tmp_path, capsys) -> None:
    out = tmp_path / "back.npz"
    assert main(["import", str(exported), "--out", str(out)]) == 0
    assert np.array_equal(load_model(out).weights.exc, read_nir_model(exported).weights.exc)


def test_another_tools_graph_of_the_same_shape_is_read(lif_model, exported, tmp_path) -> None:
    """Renamed nodes, one net weight node instead of two, r != tau folded into the weights, its own sidecar."""
    g = nir.read(exported)
    n = g.nodes
    gain = 2.0
    out = n["output_neurons"]
    lif = nir.LIF(tau=out.tau, r=gain * out.tau, v_leak=out.v_leak, v_threshold=out.v_threshold, v_reset=out.v_reset)
    nodes = {
        "in": n["input"],
        "layer0": n["input_neurons"],
        "fc": nir.Affine(
            weight=(n["excitatory"].weight + n["inhibitory"].weight) / gain, bias=n["excitatory"].bias / gain
        ),
        "layer1": lif,
        "rec": nir.Linear(weight=n["lateral"].weight / gain),
        "out": n["output"],
    }
    edges = [
        ("in", "layer0"),
        ("layer0", "fc"),
        ("fc", "layer1"),
        ("layer1", "rec"),
        ("rec", "layer1"),
        ("layer1", "out"),
    ]
    foreign = tmp_path / "foreign.nir"
    nir.write(foreign, nir.NIRGraph(nodes=nodes, edges=edges))
    with pytest.raises(ModelFileError, match="sidecar foreign.nir.json is missing"):
        read_nir_model(foreign)
    back = read_nir_model(foreign, sidecar_path(exported))
    net = lif_model.weights.exc + lif_model.weights.inh
    assert np.allclose(back.weights.exc + back.weights.inh, net, rtol=1e-12, atol=1e-15)
    a, b = servo_report(lif_model, servo=SERVO).summary(), servo_report(back, servo=SERVO).summary()
    assert np.allclose(a["final_error_mm"], b["final_error_mm"], rtol=1e-6)


def test_an_izhikevich_model_is_refused(model_file, tmp_path, capsys) -> None:
    out = tmp_path / "izh.nir"
    assert main(["export", str(model_file), "--nir", str(out)]) == 2
    err = capsys.readouterr().err
    assert "NIR has no Izhikevich neuron" in err and "planar2dof-lif" in err
    assert not out.exists() and not sidecar_path(out).exists()


def _rewrite(path: Path, edit) -> None:
    with h5py.File(path, "r+") as f:
        edit(f["node"]["nodes"])


def _bad_type(nodes) -> None:
    del nodes["lateral"]["type"]
    nodes["lateral"].create_dataset("type", data="Conv9d", dtype=h5py.string_dtype())


def _nan_tau(nodes) -> None:
    tau = nodes["output_neurons"]["tau"][()]
    tau[3] = np.nan
    del nodes["output_neurons"]["tau"]
    nodes["output_neurons"].create_dataset("tau", data=tau)


def _known_but_foreign(nodes) -> None:
    delay = nodes.create_group("wait")
    delay.create_dataset("type", data="Delay", dtype=h5py.string_dtype())
    delay.create_dataset("delay", data=np.ones(3))


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (_bad_type, "node 'lateral' is of type 'Conv9d'"),
        (_known_but_foreign, "node 'wait' is of type 'Delay'"),
        (_nan_tau, "node 'output_neurons' has NaN or inf in tau"),
    ],
)
def test_a_damaged_graph_is_refused_naming_the_node(exported, tmp_path, capsys, damage, message) -> None:
    path = _copy(exported, tmp_path)
    _rewrite(path, damage)
    with pytest.raises(ModelFileError, match=message):
        read_nir_model(path, sidecar_path(path))
    out = tmp_path / "m.npz"
    assert main(["import", str(path), "--sidecar", str(sidecar_path(path)), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_shapes_that_do_not_fit_are_refused(lif_model, exported, tmp_path) -> None:
    """A graph of another network size than the sidecar's, and a weight node wired another way."""
    small = train(load_settings("planar2dof-lif", ["training.iterations=5", "network.neurons_per_bundle=20"])).model
    other = tmp_path / "small.nir"
    export_nir(small, other)
    with pytest.raises(ModelFileError, match="node 'input_neurons' has 80 neurons; the sidecar's network has 144"):
        read_nir_model(other, sidecar_path(exported))
    g = nir.read(exported)
    g.edges = [e for e in g.edges if e != ("inhibitory", "output_neurons")] + [("inhibitory", "output")]
    rewired = tmp_path / "rewired.nir"
    nir.write(rewired, nir.NIRGraph(nodes=g.nodes, edges=g.edges, type_check=False))
    with pytest.raises(ModelFileError, match="node 'output' must read one LIF node"):
        read_nir_model(rewired, sidecar_path(exported))


def test_a_truncated_file_and_a_stale_sidecar_are_refused(exported, tmp_path, capsys) -> None:
    path = _copy(exported, tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="is not a readable NIR graph"):
        read_nir_model(path)
    out = tmp_path / "m.npz"
    assert main(["import", str(path), "--out", str(out)]) == 2 and not out.exists()
    path.write_bytes(data)
    _rewrite(path, lambda nodes: nodes["lateral"]["weight"].write_direct(0.5 * nodes["lateral"]["weight"][()]))
    with pytest.raises(ModelFileError, match="was written for another graph"):
        read_nir_model(path)


def test_export_writes_nothing_when_the_model_is_bad(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a model")
    out = tmp_path / "x.nir"
    assert main(["export", str(bad), "--nir", str(out)]) == 2
    assert not out.exists() and not sidecar_path(out).exists()


def test_export_of_the_conjunctive_layout_round_trips(tmp_path) -> None:
    model = train(load_settings("planar2dof-lif", ["training.iterations=20", "network.layout=conjunctive"])).model
    out = tmp_path / "c.nir"
    export_nir(model, out)
    back = read_nir_model(out)
    assert back.layout.name == "conjunctive"
    assert np.allclose(back.weights.exc, model.weights.exc, rtol=1e-15, atol=0)
    save_model(back, tmp_path / "c.npz")
