"""The layout defaults of 0.19.0: ``network.layout = "auto"``, and the conjunctive layout's own output size and rest
snap (docs/layouts.md).

"auto" stands for the conjunctive layout on an arm of more than two joints, for the paper's separate layout on the
paper's 2-DOF arm; the paper's presets name their layout. The conjunctive layout resolves ``network.neurons_per_bundle
= "auto"`` for its output bundles to 68 neurons and ``network.drive.rest_snap_mv = "auto"`` to 0.001 mV; a model file
written before either existed loads as it was trained.
"""

from __future__ import annotations

import json
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from paths import DATA

from dmsnn.config import effective_settings, load_config, preset_names
from dmsnn.errors import ConfigError
from dmsnn.modelio import load_model, save_model
from dmsnn.robots import make_robot
from dmsnn.settings_tree import load_settings
from dmsnn.training import train
from dmsnn.training.memory import network_size

PLANAR4 = '[robot]\nkind = "planar"\nlink_lengths_m = [0.3, 0.25, 0.2, 0.15]\n'
PLANAR4 += "joint_ranges_deg = [[0, 60], [20, 80], [10, 70], [10, 70]]\n"
MODELS_0_19 = DATA / "models-0.19"  # written by dmsnn 0.19.0 (tests/test_one_key.py)
PAPER_PRESETS = ("planar2dof", "planar2dof-lif", "planar2dof-long", "planar3link", "ur3-planar", "ur3-spatial")


def _preset_table(name: str) -> dict:
    return tomllib.loads(resources.files("dmsnn.presets").joinpath(f"{name}.toml").read_text())


def _by_key(rows):
    return {key: (value, where) for key, value, where in rows}


@pytest.fixture
def planar4(tmp_path: Path) -> Path:
    path = tmp_path / "planar4.toml"
    path.write_text(PLANAR4)
    return path


def test_auto_is_the_paper_layout_on_the_paper_arm_and_conjunctive_beyond_two_joints(planar4: Path) -> None:
    assert load_config()["network"]["layout"] == "separate"  # the defaults: the paper's arm
    assert load_config(planar4)["network"]["layout"] == "conjunctive"
    dh = {"robot": {"kind": "dh", "model": "ur5e", "half_range_deg": 30.0}}
    assert load_config(dh)["network"]["layout"] == "conjunctive"
    assert load_config(planar4, ["network.layout=separate"])["network"]["layout"] == "separate"  # named: kept


def test_every_preset_names_its_layout_and_the_papers_name_separate() -> None:
    layouts = {name: _preset_table(name).get("network", {}).get("layout") for name in preset_names()}
    assert all(layouts[name] == "separate" for name in (*PAPER_PRESETS, "ur3-kinematic"))
    assert all(layout in ("separate", "conjunctive") for name, layout in layouts.items() if name != "summation")


def test_dmsnn_config_says_what_auto_chose_and_why(planar4: Path) -> None:
    rows = _by_key(effective_settings(planar4))
    assert rows["network.layout"] == (
        "conjunctive",
        'auto: 4 joints, a posture-dependent map (separate 1-D bundles learn none) [config: "auto", default]',
    )
    assert _by_key(effective_settings())["network.layout"][0] == "separate"
    assert _by_key(effective_settings("planar3link"))["network.layout"] == ("separate", "preset planar3link")


def test_the_conjunctive_layout_has_its_own_output_size_and_rest_snap(planar4: Path) -> None:
    cfg = load_config(planar4, ["training.iterations=20"])
    spec = train(load_settings(cfg)).model.spec
    assert [b.size for b in spec.outputs] == [68] * 4 and spec.drive.rest_snap_mv == 0.001
    rows = _by_key(effective_settings(planar4))
    assert rows["network.neurons_per_bundle"] == (68, 'auto: conjunctive layout [config: "auto", default]')
    assert rows["network.drive.rest_snap_mv"] == (0.001, 'auto: conjunctive layout [config: "auto", default]')
    # the paper's values, set: used by this layout too
    off = ["training.iterations=20", "network.neurons_per_bundle=36"]
    spec = train(load_settings(planar4, [*off, "network.drive.rest_snap_mv=false"])).model.spec
    assert [b.size for b in spec.outputs] == [36] * 4 and spec.drive.rest_snap_mv is None
    separate = train(load_settings(planar4, ["training.iterations=20", "network.layout=separate"])).model.spec
    assert [b.size for b in separate.outputs] == [36] * 4 and separate.drive.rest_snap_mv is None


def _outputs_per_bundle(name: str, *overrides: str) -> int:
    cfg = load_config(name, overrides)
    robot = make_robot(cfg["robot"])
    return network_size(load_settings(cfg), robot.n_joints, robot.task_dim)[1] // robot.n_joints


def test_the_presets_keep_the_output_size_their_figures_were_measured_with() -> None:
    assert _outputs_per_bundle("planar2dof", "network.layout=conjunctive") == 36
    assert _outputs_per_bundle("ur5e-kinematic") == 36 and _outputs_per_bundle("panda-kinematic") == 36
    assert _outputs_per_bundle("ur3-planar", "network.layout=conjunctive") == 68
    assert _outputs_per_bundle("ur3-spatial") == 136  # the paper's layout keeps the paper's sizes
    # the layout's own 68, measured no worse than the paper's 136 (docs/layouts.md)
    assert _outputs_per_bundle("ur3-spatial", "network.layout=conjunctive") == 68
    assert _outputs_per_bundle("ur5e-camera") == 68


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("network.neurons_per_bundle=1", r"network\.neurons_per_bundle must be .*\[2, 4096\]"),
        ("network.drive.rest_snap_mv=2.0", r"network\.drive\.rest_snap_mv must be .*\(0\.0, 1\.0\]"),
        ("network.layout=grid", r"network\.layout must be one of \['auto', 'separate', 'conjunctive'\]"),
    ],
)
def test_bad_values_are_refused_naming_the_key_and_the_range(override: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_config("planar2dof", ["network.layout=conjunctive", override])


def _rewrite(path: Path, out: Path, edit) -> Path:
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(bytes(arrays["header"]).decode())
    edit(header["config"]["network"])
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(out, **arrays)
    return out


def test_older_model_files_load_as_they_were_trained(tmp_path: Path) -> None:
    # a 3-joint model of a format without network.layout: the paper's layout, not what "auto" picks today
    sep = save_model(train(load_settings("planar3link", ["training.iterations=20"])).model, tmp_path / "s.npz")

    def no_layout(net: dict) -> None:
        for key in ("layout", "conjunctive"):
            del net[key]
        del net["synapses"]["outgoing_budget"]

    old = load_model(_rewrite(sep, tmp_path / "old.npz", no_layout))
    assert old.layout.name == "separate" and old.spec.n_neurons == 8 * 36

    # a conjunctive model of 0.18 (a 0.19.0 file without the keys 0.19 added): its outputs of the network's size, no
    # rest snap
    def before_019(net: dict) -> None:
        for key in ("neurons_per_bundle", "rest_snap_mv"):
            del net["conjunctive"][key]

    back = load_model(_rewrite(MODELS_0_19 / "conjunctive.npz", tmp_path / "c018.npz", before_019))
    assert [b.size for b in back.spec.outputs] == [36] * 2 and back.spec.drive.rest_snap_mv is None
    assert back.spec.n_neurons == 1900 + 2 * 36
