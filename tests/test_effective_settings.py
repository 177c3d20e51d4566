"""`dmsnn config`: every setting the engine gets and where it came from, an "auto" shown as what it stands for."""

from __future__ import annotations

from pathlib import Path

import pytest

from dmsnn.cli import main
from dmsnn.config import effective_settings
from dmsnn.model.layouts.base import AUTO_KEYS
from dmsnn.settings_tree import load_settings
from dmsnn.training import train


def _by_key(rows):
    return {key: (value, where) for key, value, where in rows}


def test_the_conjunctive_layout_shows_what_its_auto_stands_for() -> None:
    rows = _by_key(effective_settings("planar2dof", ["network.layout=conjunctive"]))
    assert rows["network.stdp.s"] == (0.02, 'auto: conjunctive layout [config: "auto", default]')
    assert rows["network.drive.input_floor"] == (0.05, 'auto: conjunctive layout [config: "auto", default]')
    assert rows["network.synapses.incoming_budget"] == (None, 'auto: conjunctive layout [config: "auto", default]')
    assert rows["network.neurons_per_bundle"] == (36, "preset planar2dof")  # set: used by this layout too
    assert rows["network.layout"] == ("conjunctive", "--set")
    assert rows["robot.link_lengths_m"] == ([0.3, 0.3], "preset planar2dof")
    assert rows["servo.seed"] == (100, "default")


def test_the_separate_layout_resolves_auto_to_the_papers_values() -> None:
    rows = _by_key(effective_settings("planar2dof"))
    assert rows["network.stdp.s"] == (0.005, 'auto: separate layout [config: "auto", default]')
    assert rows["network.synapses.incoming_budget"] == (128.0, 'auto: separate layout [config: "auto", default]')


@pytest.mark.parametrize("layout", ["separate", "conjunctive"])
def test_what_is_shown_is_what_the_engine_gets(layout: str) -> None:
    """Every key whose value depends on the layout holds, in the built spec, exactly the value shown."""
    overrides = [f"network.layout={layout}", "training.iterations=20", "network.neurons_per_bundle=auto"]
    spec = train(load_settings("planar2dof", overrides)).model.spec
    rows = _by_key(effective_settings("planar2dof", overrides))
    assert [b.size for b in spec.outputs] == [rows["network.neurons_per_bundle"][0]] * 2
    for key in (k for k in AUTO_KEYS if k != "network.neurons_per_bundle"):
        part, field = key.split(".")[1:]
        assert getattr(getattr(spec, part), field) == rows[key][0], key


def test_a_file_and_its_overrides_are_named(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text('[robot]\nkind = "planar"\nlink_lengths_m = [0.4, 0.3]\njoint_ranges_deg = [[0, 90], [30, 120]]\n')
    rows = _by_key(effective_settings(path, ["training.seed=3"]))
    assert rows["robot.link_lengths_m"] == ([0.4, 0.3], f"file {path}")
    assert rows["training.seed"] == (3, "--set")
    assert rows["training.iterations"][1] == "default"


def test_the_command_prints_one_line_a_setting(capsys: pytest.CaptureFixture) -> None:
    assert main(["config", "planar2dof", "--set", "network.layout=conjunctive"]) == 0
    lines = capsys.readouterr().out.splitlines()
    line = next(x for x in lines if x.startswith("network.stdp.s "))
    assert line.split("#")[0].strip() == "network.stdp.s = 0.02"
    assert line.split("#")[1].strip() == 'auto: conjunctive layout [config: "auto", default]'
    assert len(lines) == len(effective_settings("planar2dof", ["network.layout=conjunctive"]))
    assert main(["config", "planar2dof", "--set", "network.stdp.s=-1"]) == 2


def test_an_auto_setting_shows_what_it_stands_for_on_the_configs_arm() -> None:
    """ "auto" is shown as its value on the config's robot, with the reason and the config's own value: the 6-joint
    UR5e for a 3-D task gets the line pull and 32 directions, the paper's 2-joint arm the paper's loop."""
    sets = ['servo.path_gain_per_s="auto"', 'servo.integral_gain_per_s="auto"', 'network.conjunctive.directions="auto"']
    rows = _by_key(effective_settings("ur5e-kinematic", sets))
    assert rows["servo.path_gain_per_s"] == (10.0, 'auto: 6 joints for a 3-D task [config: "auto", --set]')
    assert rows["servo.integral_gain_per_s"] == (2.0, 'auto: 6 joints for a 3-D task [config: "auto", --set]')
    assert rows["network.conjunctive.directions"] == (32, 'auto: a 3-D task [config: "auto", --set]')
    paper = _by_key(effective_settings("planar2dof"))
    assert paper["servo.path_gain_per_s"] == (0.0, 'auto: 2 joints for a 2-D task [config: "auto", default]')
    assert paper["network.conjunctive.directions"] == (19, "preset planar2dof")  # a number is shown as given
