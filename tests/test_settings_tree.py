"""The Settings tree: the validated config as read-only objects, one variant function, the dict at the edges."""

import copy
import pickle

import numpy as np
import pytest

from dmsnn.config import load_config, preset_names
from dmsnn.errors import ConfigError
from dmsnn.model import StdpRule
from dmsnn.robots import make_robot
from dmsnn.settings import Control
from dmsnn.settings_tree import Settings, load_settings
from dmsnn.training import train
from dmsnn.training.memory import network_size

FOUR_LINKS = {"kind": "planar", "link_lengths_m": [0.2] * 4, "joint_ranges_deg": [[0.0, 90.0]] * 4}


def test_every_table_is_its_declaring_class_object_holding_the_configs_values():
    cfg = load_config("ur3-spatial", ["training.iterations=700"])
    settings = load_settings("ur3-spatial", ["training.iterations=700"])
    assert settings.to_dict() == cfg
    assert settings.training.iterations == 700 == cfg["training"]["iterations"]
    assert isinstance(settings.network.stdp.values, StdpRule)
    assert settings.network.stdp.s == cfg["network"]["stdp"]["s"]
    assert settings.network.conjunctive.grid == cfg["network"]["conjunctive"]["grid"]
    assert settings.control.online_learning.coding_rate == cfg["control"]["online_learning"]["coding_rate"]
    assert settings.engine.numba.threads == cfg["engine"]["numba"]["threads"]
    assert settings.robot == settings.get("robot") == cfg["robot"]
    assert settings.get("network.stdp") == cfg["network"]["stdp"]


def test_si_views_are_the_declared_values_in_seconds():
    settings = load_settings(None, ["control.period_ms=25"])
    assert settings.control.period_s == pytest.approx(0.025)
    assert Control().period_s == pytest.approx(Control().period_ms / 1e3)


def test_settings_are_read_only_and_their_values_do_not_reach_back():
    settings = load_settings()
    with pytest.raises(AttributeError, match="read-only.*replace"):
        settings.training = None
    with pytest.raises(AttributeError, match="read-only.*replace"):
        settings.training.iterations = 5
    settings.robot["kind"] = "dh"  # a copy
    settings.to_dict()["training"]["iterations"] = 5  # a copy
    settings.get("training")["iterations"] = 5
    assert settings.training.iterations == 3000 and settings.to_dict()["training"]["iterations"] == 3000
    assert settings.robot["kind"] == "planar"


def test_unknown_names_are_errors_that_say_where():
    settings = load_settings()
    with pytest.raises(AttributeError, match=r"\[training\] has no setting or table 'iteration'"):
        _ = settings.training.iteration
    with pytest.raises(AttributeError, match="no config table \\[trainin\\]"):
        _ = settings.trainin
    with pytest.raises(KeyError, match="no setting 'network.nothing'"):
        settings.get("network.nothing")


def test_replace_makes_a_validated_variant_and_leaves_the_original():
    settings = load_settings()
    variant = settings.replace("training.iterations", 600, "servo.seed", 7)
    assert (variant.training.iterations, variant.servo.seed) == (600, 7)
    assert (settings.training.iterations, settings.servo.seed) == (3000, 100)
    assert variant == load_settings(None, ["training.iterations=600", "servo.seed=7"])
    with pytest.raises(ConfigError, match="training.iterations"):
        settings.replace("training.iterations", -1)
    with pytest.raises(ConfigError, match="unknown key training.iteration"):
        settings.replace("training.iteration", 5)
    with pytest.raises(TypeError, match="pairs"):
        settings.replace("training.iterations")


def test_replace_resolves_auto_again_for_the_variant():
    """The default layout is "auto": the paper's separate layout for 2 joints, the conjunctive for more. A variant
    with another arm gets the layout "auto" gives that arm, not the one resolved for the first."""
    settings = load_settings()
    assert settings.network.layout == "separate"
    assert settings.replace("robot", FOUR_LINKS).network.layout == "conjunctive"
    pinned = load_settings(None, ["network.layout=separate"])
    assert pinned.replace("robot", FOUR_LINKS).network.layout == "separate"


def test_load_settings_takes_a_settings_object_and_varies_it_by_overrides():
    settings = load_settings("planar2dof")
    assert load_settings(settings) is settings
    assert load_settings(settings, ["training.seed=3"]) == settings.replace("training.seed", 3)


def test_the_layout_is_built_once_per_shape():
    settings = load_settings(None, ["network.layout=conjunctive"])
    assert settings.layout_for(2, 2) is settings.layout_for(2, 2)
    assert settings.layout_for(2, 2).name == "conjunctive"
    n_in, n_out = network_size(settings, 2, 2)
    assert n_out == 2 * settings.layout_for(2, 2).output_size


def test_training_from_settings_equals_training_from_the_same_config_twice():
    """The trainer reads the tree; the model it makes keeps the config dict (the model file's header)."""
    settings = load_settings("planar2dof", ["training.iterations=30"])
    a, b = train(settings).model, train(load_settings(settings.to_dict())).model
    assert a.settings == settings
    assert np.array_equal(a.weights.exc, b.weights.exc) and np.array_equal(a.weights.inh, b.weights.inh)
    assert a.spec is a.spec and a.layout is a.layout  # built once


def test_settings_compare_by_value_and_are_not_hashable():
    assert load_settings() == load_settings()
    assert load_settings() != load_settings(None, ["training.seed=1"])
    with pytest.raises(TypeError):
        hash(load_settings())
    assert "Settings(robot='planar'" in repr(Settings(load_config(), load_config()))


@pytest.mark.parametrize("preset", preset_names())
def test_every_presets_robot_builds_from_its_settings(preset):
    """The robot factory checks the table's types (lists of joint names, ranges): the settings hand it the table as
    the config holds it."""
    settings = load_settings(preset)
    assert make_robot(settings.robot).n_joints == make_robot(load_config(preset)["robot"]).n_joints


def test_settings_and_a_model_holding_them_pickle_and_copy():
    """Runs go to other processes (Dask workers) pickled, with their settings and their models."""
    settings = load_settings(None, ["network.layout=conjunctive", "training.iterations=20"])
    for again in (pickle.loads(pickle.dumps(settings)), copy.deepcopy(settings), copy.copy(settings)):
        assert again == settings and again.network.conjunctive.grid == settings.network.conjunctive.grid
        assert again.replace("training.seed", 4).training.seed == 4
    table = pickle.loads(pickle.dumps(settings.network))
    assert table.stdp.values == settings.network.stdp.values
    model = train(settings).model
    back = pickle.loads(pickle.dumps(model))
    assert back.settings == model.settings and np.array_equal(back.weights.exc, model.weights.exc)
    assert back.spec.n_neurons == model.spec.n_neurons
