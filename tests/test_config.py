"""Config loading, overrides and validation errors that name the field and range."""

import pytest

from dmsnn.config import load_config, parse_override, preset_names
from dmsnn.errors import ConfigError
from dmsnn.model.layouts import LAYOUTS


def test_presets_load_and_validate():
    assert {"planar2dof", "planar3link", "planar2dof-long"} <= set(preset_names())
    for name in preset_names():
        net = load_config(name)["network"]
        assert LAYOUTS[net["layout"]].output_size_of(net) >= 2


def test_paper_values_in_preset():
    cfg = load_config("planar2dof")
    net = cfg["network"]
    assert net["neurons_per_bundle"] == 36
    assert net["output_neuron"] == {"a": 0.02, "b": 0.15, "c": -55.0, "d": 6.0}
    assert net["input_neuron"] == {"a": 0.1, "b": 0.2, "c": -65.0, "d": 2.0}
    assert (net["stdp"]["tau1_ms"], net["stdp"]["tau2_ms"], net["stdp"]["window_ms"]) == (20.0, 18.0, 30.0)
    assert (net["synapses"]["c_i"], net["synapses"]["c_e"]) == (-4.0, 4.0)
    assert cfg["network"]["timing"]["iteration_ms"] == 80.0


def test_overrides_parse_toml_literals():
    cfg = load_config(
        "planar2dof",
        [
            "training.iterations=500",
            "robot.link_lengths_m=[0.4, 0.2]",
            "network.stdp.pairing=all",
            "network.synapses.incoming_budget=false",
        ],
    )
    assert cfg["training"]["iterations"] == 500
    assert cfg["robot"]["link_lengths_m"] == [0.4, 0.2]
    assert cfg["network"]["stdp"]["pairing"] == "all"
    assert cfg["network"]["synapses"]["incoming_budget"] is None
    assert parse_override("a.b=hello") == (["a", "b"], "hello")


@pytest.mark.parametrize(
    "override, match",
    [
        ("network.neurons_per_bundle=1", r"network\.neurons_per_bundle must be an integer in \[2, 4096\]"),
        ("network.neurons_per_bundle=3.5", r"network\.neurons_per_bundle must be an integer"),
        ("training.iterations=0", r"training\.iterations must be an integer in \[1,"),
        ("network.stdp.kind=hebbian", r"network\.stdp\.kind must be one of \['symmetric', 'antisymmetric'\]"),
        ("network.synapses.c_e=-1", r"network\.synapses\.c_e must be a number in \(0\.0, 1000\.0\]"),
        (
            "network.output_neuron={a=0.02, b=0.15, c=-55}",
            r"network\.output_neuron \(izhikevich\) must have exactly the keys a, b, c, d",
        ),
        ("network.xdot_range=[1, -1]", r"network\.xdot_range must have low < high"),
        ("network.tuning_width_steps=nan", r"network\.tuning_width_steps must be a number"),
        ("servo.success_mm=0", r"servo\.success_mm must be a number in \(0\.0,"),
        ("network.bogus=1", r"unknown key network\.bogus"),
        ("robot.kind=hexapod", r"robot\.kind"),
        ("robot.link_lengths_m=[0.3, -0.1]", r"robot\.link_lengths_m"),
        ("robot.joint_ranges_deg=[[0, 90]]", r"robot\.joint_ranges_deg"),
    ],
)
def test_validation_errors_name_field_and_range(override, match):
    with pytest.raises(ConfigError, match=match):
        load_config("planar2dof", [override])


def test_malformed_file_and_unknown_section(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[network\nneurons_per_bundle = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)
    extra = tmp_path / "extra.toml"
    extra.write_text("[nonsense]\nx = 1\n")
    with pytest.raises(ConfigError, match=r"unknown config section \[nonsense\]"):
        load_config(extra)
    with pytest.raises(ConfigError, match="no such file and not a preset"):
        load_config(tmp_path / "missing.toml")


def test_override_syntax_errors():
    with pytest.raises(ConfigError, match="section.key=value"):
        load_config("planar2dof", ["training.iterations"])
    with pytest.raises(ConfigError, match="must be dotted"):
        load_config("planar2dof", ["iterations=5"])


def test_a_file_named_like_a_preset_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "planar2dof").mkdir()  # e.g. a run's output directory: the preset is still meant
    assert load_config("planar2dof")["network"]["conjunctive"]["grid"] == 10
    (tmp_path / "ur3-kinematic").write_text("[training]\niterations = 7\n")
    with pytest.raises(ConfigError, match="name of a preset and of a file.*./ur3-kinematic"):
        load_config("ur3-kinematic")
    assert load_config("./ur3-kinematic")["training"]["iterations"] == 7
