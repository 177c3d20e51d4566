"""One key per value: the settings whose value depends on the layout default to "auto", which each layout resolves
to its own value (the numbers of 0.19.0, pinned here), and a value a config or ``--set`` gives reaches the network
under every layout. A config file may give such a key for one layout only (``[with_layout.NAME]``); a config or a
model file of 0.19, whose ``[network.conjunctive]`` held a second key for these values, reads as 0.19 read it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from paths import DATA

from dmsnn.config import effective_settings, load_config
from dmsnn.errors import ConfigError
from dmsnn.model import NetworkSpec
from dmsnn.model.from_config import build_spec, differential_map_layout
from dmsnn.model.layouts import LAYOUTS, Layout
from dmsnn.model.layouts.base import AUTO_KEYS
from dmsnn.modelio import load_model
from dmsnn.robots import make_robot
from dmsnn.settings_tree import load_settings
from dmsnn.training.trainer import make_samples, prepare
from dmsnn.tuning.algorithm1 import TuneSettings, step_config

MODELS_0_19 = DATA / "models-0.19"  # written by dmsnn 0.19.0, 20 training iterations each

# What "auto" stood for in 0.19.0: the general keys' defaults with the paper's layout, the [network.conjunctive]
# keys that replaced them with the conjunctive layout
PINNED = {
    "separate": {
        "network.neurons_per_bundle": 36,
        "network.stdp.s": 0.005,
        "network.drive.input_current": 4.0,
        "network.drive.input_floor": 0.0,
        "network.drive.rest_snap_mv": None,
        "network.synapses.incoming_budget": 128.0,
        "network.synapses.outgoing_budget": None,
    },
    "conjunctive": {
        "network.neurons_per_bundle": 68,
        "network.stdp.s": 0.02,
        "network.drive.input_current": 12.0,
        "network.drive.input_floor": 0.05,
        "network.drive.rest_snap_mv": 0.001,
        "network.synapses.incoming_budget": None,
        "network.synapses.outgoing_budget": 24.0,
    },
}
# a value of each key that is neither layout's "auto", as --set gives it and as the spec then holds it
SET = {
    "network.neurons_per_bundle": ("20", 20),
    "network.stdp.s": ("0.011", 0.011),
    "network.drive.input_current": ("7.5", 7.5),
    "network.drive.input_floor": ("0.125", 0.125),
    "network.drive.rest_snap_mv": ("0.25", 0.25),
    "network.synapses.incoming_budget": ("96.0", 96.0),
    "network.synapses.outgoing_budget": ("12.0", 12.0),
}


def _spec(source: str, overrides: list[str]) -> tuple[NetworkSpec, Layout]:
    """The differential-map network of a config (bundle ranges of -1..1: the values here do not depend on them)."""
    cfg = load_config(source, overrides)
    robot = make_robot(cfg["robot"])
    layout = differential_map_layout(cfg, robot.n_joints, robot.task_dim)
    names = layout.task.scalars + layout.task.velocity_names + layout.task.outputs
    return build_spec(cfg, {n: (-1.0, 1.0) for n in names}, robot.n_joints, robot.task_dim), layout


def _value(spec: NetworkSpec, key: str) -> object:
    """The value the engine gets for a key of AUTO_KEYS."""
    if key == "network.neurons_per_bundle":
        sizes = {b.size for b in spec.outputs}
        assert len(sizes) == 1
        return sizes.pop()
    part, field = key.split(".")[1:]
    return getattr(getattr(spec, part), field)


def test_every_layout_resolves_every_layout_dependent_key() -> None:
    assert set(PINNED) == set(LAYOUTS) and set(SET) == set(AUTO_KEYS)
    for name, cls in LAYOUTS.items():
        assert cls.auto_values() == PINNED[name]


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_auto_resolves_to_the_numbers_of_0_19(layout: str) -> None:
    spec, _ = _spec("planar2dof", [f"network.layout={layout}", "network.neurons_per_bundle=auto"])
    assert {key: _value(spec, key) for key in AUTO_KEYS} == PINNED[layout]


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
@pytest.mark.parametrize("key", AUTO_KEYS)
def test_a_value_the_user_sets_reaches_the_network_under_every_layout(layout: str, key: str) -> None:
    text, value = SET[key]
    assert value not in (PINNED["separate"][key], PINNED["conjunctive"][key])
    spec, _ = _spec("planar2dof", [f"network.layout={layout}", f"{key}={text}"])
    assert _value(spec, key) == value
    row = {
        k: (v, where) for k, v, where in effective_settings("planar2dof", [f"network.layout={layout}", f"{key}={text}"])
    }
    assert row[key] == (value, "--set")


def test_the_conjunctive_weight_scale_is_one_key_for_both_posture_codes() -> None:
    conj = ["network.layout=conjunctive"]
    centres = [*conj, "network.conjunctive.posture_code=centres", "network.conjunctive.max_input_neurons=380"]
    assert _spec("planar2dof", conj)[1].control_weight_scale() == 3.0  # "auto", as 0.19.0's two keys
    assert _spec("planar2dof", centres)[1].control_weight_scale() == 64.0
    for overrides in (conj, centres):
        assert (
            _spec("planar2dof", [*overrides, "network.conjunctive.weight_scale=5.0"])[1].control_weight_scale() == 5.0
        )
    rows = {k: (v, where) for k, v, where in effective_settings("planar2dof", centres)}
    assert rows["network.conjunctive.weight_scale"] == (64.0, 'auto: centres code [config: "auto", default]')


def test_algorithm_1s_tuned_s_reaches_the_conjunctive_network() -> None:
    cfg = load_config("planar2dof", ["network.layout=conjunctive", "training.iterations=40"])
    tuned, info = step_config(cfg, 0.15, TuneSettings())
    assert info["s"] != PINNED["conjunctive"]["network.stdp.s"]
    robot = make_robot(tuned["robot"])
    samples = make_samples(load_settings(tuned), robot, 40, np.random.default_rng(0))
    spec = prepare(load_settings(tuned), robot.joint_ranges_rad, samples).spec
    assert spec.stdp.s == info["s"] and spec.synapses.c_e == tuned["network"]["synapses"]["c_e"]


def test_a_preset_gives_values_for_one_layout_beneath_the_command_line() -> None:
    separate, _ = _spec("ur3-spatial", [])
    assert (_value(separate, "network.neurons_per_bundle"), separate.stdp.s) == (136, 0.003)
    assert separate.synapses.incoming_budget == 224.0
    conj, _ = _spec("ur3-spatial", ["network.layout=conjunctive"])  # the conjunctive layout's own, as in 0.19.0
    assert {key: _value(conj, key) for key in AUTO_KEYS} == PINNED["conjunctive"]
    mine, _ = _spec("ur3-spatial", ["network.stdp.s=0.01", "network.neurons_per_bundle=40"])
    assert (_value(mine, "network.neurons_per_bundle"), mine.stdp.s, mine.synapses.incoming_budget) == (40, 0.01, 224.0)
    rows = {k: (v, where) for k, v, where in effective_settings("ur3-spatial", ["network.stdp.s=0.01"])}
    assert rows["network.stdp.s"] == (0.01, "--set")
    assert rows["network.synapses.incoming_budget"] == (224.0, "preset ur3-spatial [with_layout.separate]")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[network.stdp]\ns = 0.004\n[with_layout.separate]\nnetwork.stdp.s = 0.003\n",
            r"with_layout\.separate\.network\.stdp\.s = 0\.003 and network\.stdp\.s = 0\.004",
        ),
        (
            "[with_layout.separate]\ntraining.seed = 3\n",
            r"with_layout\.separate\.training\.seed: only the keys whose default depends on the layout",
        ),
        ("[with_layout.grid]\nnetwork.stdp.s = 0.003\n", r"\[with_layout\.grid\]: a table per layout"),
        (
            "[with_layout.conjunctive]\nnetwork.stdp.s = -1\n",
            r"with_layout\.conjunctive\.network\.stdp\.s must be .*\[0\.0, 100\.0\]",
        ),
    ],
)
def test_layout_values_that_cannot_be_used_are_refused_naming_the_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(path)


def test_a_config_of_0_19_reads_as_0_19_read_it(tmp_path: Path) -> None:
    path = tmp_path / "old.toml"
    path.write_text(
        "[network]\nneurons_per_bundle = 30\n[network.conjunctive]\ns = 0.03\nneurons_per_bundle = false\n"
        "outgoing_budget = 16.0\nrest_snap_mv = false\n"
    )
    conj, _ = _spec(str(path), ["network.layout=conjunctive"])
    assert (conj.stdp.s, _value(conj, "network.neurons_per_bundle"), conj.drive.rest_snap_mv) == (0.03, 30, None)
    assert (conj.synapses.incoming_budget, conj.synapses.outgoing_budget) == (None, 16.0)
    separate, _ = _spec(str(path), [])  # the paper's layout never read them
    assert (separate.stdp.s, separate.synapses.incoming_budget, separate.synapses.outgoing_budget) == (
        0.005,
        128.0,
        None,
    )
    assert _spec(str(path), ["network.layout=conjunctive", "network.stdp.s=0.04"])[0].stdp.s == 0.04  # --set: used


@pytest.mark.parametrize(
    ("text", "overrides", "message"),
    [
        (
            "[network.stdp]\ns = 0.004\n[network.conjunctive]\ns = 0.03\n",
            [],
            r"network\.conjunctive\.s = 0\.03 .* and network\.stdp\.s = 0\.004",
        ),
        (
            "[network.conjunctive]\ncentres_weight_scale = 50.0\n",
            [],
            r"centres_weight_scale is network\.conjunctive\.weight_scale",
        ),
        (
            "",
            ["network.conjunctive.input_current=10"],
            r"network\.conjunctive\.input_current is network\.drive\.input_current",
        ),
    ],
)
def test_a_second_key_of_0_19_is_refused_where_it_is_ambiguous(
    tmp_path: Path, text: str, overrides: list[str], message: str
) -> None:
    path = tmp_path / "old.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(path, overrides)


# each file's network as 0.19.0 built it: (S, input current, input floor, rest snap, incoming and outgoing budget,
# inputs, outputs, control-time weight scale)
MODELS = {
    "separate": (0.005, 4.0, 0.0, None, 128.0, None, 144, 72, 1.0),
    "conjunctive": (0.02, 12.0, 0.05, 0.001, None, 24.0, 1900, 72, 3.0),
    # trained with network.conjunctive.{posture_code=centres, max_input_neurons=380, s=0.03, rest_snap_mv=false,
    # neurons_per_bundle=false, centres_weight_scale=50, input_current=10}, network.neurons_per_bundle=20 and
    # network.stdp.s=0.004 (the last one unused)
    "conjunctive-set": (0.03, 10.0, 0.05, None, None, 24.0, 380, 40, 50.0),
}


@pytest.mark.parametrize("name", sorted(MODELS))
def test_a_model_file_of_0_19_loads_to_the_network_it_was_trained_as(name: str) -> None:
    model = load_model(MODELS_0_19 / f"{name}.npz")
    spec = model.spec
    got = (spec.stdp.s, spec.drive.input_current, spec.drive.input_floor, spec.drive.rest_snap_mv)
    got += (spec.synapses.incoming_budget, spec.synapses.outgoing_budget, spec.n_inputs, spec.n_outputs)
    assert (*got, model.presentation.weight_scale) == MODELS[name]
    assert "s" not in model.settings.get("network.conjunctive")  # migrated: one key each


@pytest.mark.parametrize("layout", [[], {"a": 1}, 3])
def test_a_layout_that_is_no_name_is_refused_naming_the_key(layout) -> None:
    """The [with_layout] tables are looked up by the run's layout: one that is no name is refused as validate refuses
    it (found by the config fuzz test: a list raised TypeError)."""
    with pytest.raises(ConfigError, match="network.layout"):
        load_config({"network": {"layout": layout}})
